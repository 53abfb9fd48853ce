"""Coordination of a fleet: the consensus on the path parameters (no rclpy)."""
