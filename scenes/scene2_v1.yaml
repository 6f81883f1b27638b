name: scene2
version: 1
description: >
  A crossing grid: UAVs 1-3 fly west to east along y = 5, 0, -5; UAVs 4-6 fly south to north
  along x = -5, 0, 5. Four static obstacles sit in the grid's cells, and a white cylinder (the
  dynamic obstacle, r = 0.5 m) crosses the grid diagonally at 1 m/s from the moment the UAVs
  start. Paper §4.2, Fig. 5(b), Table 4.
provenance: >
  Starts and goals: Table 4, to the centimetre. The dynamic obstacle's speed (1 m/s), straight
  line and start time (with the UAVs) are the paper's; its path, its radius and the four static
  obstacles are reconstructed, since Fig. 5(b) is not in the text. Why the reconstruction is fair:
  the cylinder's path (from (-6.36, 6.36) to (10, -10)) crosses all six lanes and reaches three of
  the lane crossings, (-5, 5) at t = 1.9 s (UAV 1 reaches it at about 3 s), (0, 0) at 9.0 s (UAVs
  2 and 5 at about 8 s) and (5, -5) at 16.1 s, so it meets UAVs that have slowed for each other;
  the static obstacles stand 2.5 m from the nearest lanes, within LiDAR range, off the cylinder's
  path and clear of every start and goal.
vehicle: iris
altitude: 2.0
time_limit: 60.0
uavs:
  - {start: [-8.0, 5.0], goal: [8.0, 5.0]}
  - {start: [-8.0, 0.0], goal: [8.0, 0.0]}
  - {start: [-8.0, -5.0], goal: [8.0, -5.0]}
  - {start: [-5.0, -8.0], goal: [-5.0, 8.0]}
  - {start: [0.0, -8.0], goal: [0.0, 8.0]}
  - {start: [5.0, -8.0], goal: [5.0, 8.0]}
obstacles:
  - {polygon: [[1.900, 1.900], [3.100, 1.900], [3.100, 3.100], [1.900, 3.100]], height: 3.0}
  - {circle: {center: [-2.5, -2.5], radius: 0.6}, height: 3.0}
  - {polygon: [[7.500, 1.651], [8.349, 2.500], [7.500, 3.349], [6.651, 2.500]], height: 3.0}
  - {circle: {center: [-7.5, -2.5], radius: 0.6}, height: 3.0}
dynamic_obstacles:
  - {circle: {radius: 0.5}, start: [-6.364, 6.364], end: [10.0, -10.0], speed: 1.0, height: 3.0}
