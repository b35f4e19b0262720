"""K11 diagnosers (paper 7.1): ROS-free cores (``core``), thin nodes."""
