"""infante_control."""
