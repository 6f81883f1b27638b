"""Decision makers that turn observations into [vx, wz]: NH-ORCA and the learned policies."""
