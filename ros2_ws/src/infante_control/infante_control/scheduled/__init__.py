"""The scheduled H-infinity runtime: the bank (load, check, interpolate) and the velocity-form loops. No cvxpy."""
