"""The constrained MPC of depth and pitch (OSQP), its autopilot and depth reference."""
