name: hover
version: 1
description: >
  One iris at the origin, 2 m up, facing east, with a goal 20 m east. The foundation's test
  and demo scene.
provenance: >
  Ours, not the paper's: a minimal one-UAV scene for the cascade's closed-loop tests and the demo.
vehicle: iris
altitude: 2.0
time_limit: 60.0
uavs:
  - start: [0.0, 0.0]
    goal: [20.0, 0.0]
    yaw: 0.0
obstacles: []
