name: hover6
version: 1
description: >
  Six iris on a 6 m circle at 2 m, each facing the centre; goals diametrically opposite.
  Used by the real-time-factor benchmark (experiments/bench_rtf.py).
provenance: >
  Ours: the six-UAV count and the 6 m radius follow the paper's scene 1 (Table 4's starts lie
  on a 6 m circle); the exact layout of scene 1 comes with the sensing issue.
vehicle: iris
altitude: 2.0
time_limit: 60.0
uavs:
  - {start: [6.0, 0.0], goal: [-6.0, 0.0]}
  - {start: [3.0, 5.196], goal: [-3.0, -5.196]}
  - {start: [-3.0, 5.196], goal: [3.0, -5.196]}
  - {start: [-6.0, 0.0], goal: [6.0, 0.0]}
  - {start: [-3.0, -5.196], goal: [3.0, 5.196]}
  - {start: [3.0, -5.196], goal: [-3.0, 5.196]}
obstacles: []
