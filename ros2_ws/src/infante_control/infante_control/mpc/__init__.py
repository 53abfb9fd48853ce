"""The constrained MPC of depth and pitch (DAQP or OSQP), its step kernels, its autopilot and depth reference."""
