"""K11 decision maker (paper 7.3, 8): ROS-free problem model, exact / exhaustive /
Probability-Collectives / CP-SAT solvers, Pareto tools and the planner entry point."""
