"""Shared by both autopilots: core types, input validation, plant family, surge loop, sample clock."""
