"""infante_bag."""
