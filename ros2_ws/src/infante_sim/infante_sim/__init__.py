"""infante_sim."""
