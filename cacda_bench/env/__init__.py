"""Environment APIs over the simulator."""
