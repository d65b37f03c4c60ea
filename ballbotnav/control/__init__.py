"""A control policy's planners and controllers (paper Sec. III, IV-C): Bezier external
trajectories, the optimal shape planner, the PD tracking and PID balancing controllers."""
