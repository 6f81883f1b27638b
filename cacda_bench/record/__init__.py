"""Sinks for what the bench emits: MCAP (Foxglove's schemas) and Rerun. Nothing below imports
this package; the bench calls the `BenchListener` hooks, the sinks never call back."""
