"""What the policies are asked to do: the paper's observation layout and reward (eqs. 5–10)."""
