"""The offboard side: what the paper's companion computer ran (MAVROS-style setpoints, the height
PID). Nothing here touches the autopilot's state: it only builds MAVLink messages."""
