"""Offline design of the gain-scheduled bank: LMI synthesis (cvxpy, Clarabel). The only place that imports them."""
