"""K11 prognoser (paper 7.2): ROS-free estimation, prediction, GPR and metrics; a thin node."""
