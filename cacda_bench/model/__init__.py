"""Scene files and vehicle assets -> MjSpec -> MjModel, by name."""
