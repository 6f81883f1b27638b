name: scene1
version: 1
description: >
  Six UAVs swap positions across a 6 m circle at 2 m altitude: antipodal starts and goals,
  no obstacles. Paper §4.2, Fig. 5(a), Table 4.
provenance: >
  Starts and goals: the paper's Table 4, to the centimetre. Altitude, time limit and the absence
  of obstacles are ours: the text calls scenes 1-2 "structured" and names obstacles only for
  scene 2 (static ones and the dynamic cylinder) and scene 3. The starts lie on a circle of
  radius 6 m (5.2 ~ 6 sin 60 deg), so every path crosses the centre: the test is mutual avoidance.
vehicle: iris
altitude: 2.0
time_limit: 60.0
uavs:
  - {start: [6.0, 0.0], goal: [-6.0, 0.0]}
  - {start: [3.0, 5.2], goal: [-3.0, -5.2]}
  - {start: [-3.0, 5.2], goal: [3.0, -5.2]}
  - {start: [-6.0, 0.0], goal: [6.0, 0.0]}
  - {start: [-3.0, -5.2], goal: [3.0, 5.2]}
  - {start: [3.0, -5.2], goal: [-3.0, 5.2]}
obstacles: []
dynamic_obstacles: []
