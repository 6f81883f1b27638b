"""The multi-rate world loop: physics, autopilot, offboard link, events."""
