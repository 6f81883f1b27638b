"""PX4 SITL-compatible MAVLink endpoints for the bench's vehicles."""
