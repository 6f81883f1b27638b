"""The trainer: a fast 2-D Stage-like simulator and the paper's PPO (Algorithm 1)."""
