name: stage1
description: >
  Training stage 1 (paper §3.6, Fig. 3(a)): twelve UAVs on an 18 m circle fly to Table 3's goals
  on the far side (15 m from the centre); no obstacles.
provenance: >
  Starts and goals: Table 3, to the centimetre. The 100 s time limit is ours: 33 m legs at
  <= 1 m/s under exploration noise need ~40-60 s (../shared/reference/training_notes.md).
version: 1
vehicle: iris
altitude: 2.0
time_limit: 100.0
uavs:
  - {start: [18.0, 0.0], goal: [-15.0, 0.0]}
  - {start: [15.6, 9.0], goal: [-13.0, -7.5]}
  - {start: [9.0, 15.6], goal: [-7.5, -13.0]}
  - {start: [0.0, 18.0], goal: [0.0, -15.0]}
  - {start: [-9.0, 15.6], goal: [7.5, -13.0]}
  - {start: [-15.6, 9.0], goal: [13.0, -7.5]}
  - {start: [-18.0, 0.0], goal: [15.0, 0.0]}
  - {start: [-15.6, -9.0], goal: [13.0, 7.5]}
  - {start: [-9.0, -15.6], goal: [7.5, 13.0]}
  - {start: [0.0, -18.0], goal: [0.0, 15.0]}
  - {start: [9.0, -15.6], goal: [-7.5, 13.0]}
  - {start: [15.6, -9.0], goal: [-13.0, 7.5]}
obstacles: []
dynamic_obstacles: []
