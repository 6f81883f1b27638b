name: scene3
version: 1
description: >
  A 33 m x 25 m field of twelve irregular obstacles (triangles, a pentagon, a hexagon, an
  ellipse, thin rotated walls, an L-shape, a trapezoid, a diamond, a disc) and a dynamic
  cylinder; six UAVs cross it west to east on crossing diagonals. Paper §4.3, Fig. 5(c), Table 4.
provenance: >
  Starts and goals: Table 4, to the centimetre. "A larger unknown environment with diverse
  irregular obstacles" and a dynamic obstacle are the paper's words; the layout is reconstructed
  (Fig. 5(c) is not in the text). Why it is fair: the shapes (triangles, thin walls at angles,
  an ellipse, an L built of two convex parts, a trapezoid) are ones the training scenes never
  show (they hold only discs and squares); every start and goal keeps >= 2 m clearance; the
  cylinder (r = 0.5 m, 1 m/s, from t = 0) runs north along x = 2 and crosses every UAV's
  diagonal.
vehicle: iris
altitude: 2.0
time_limit: 120.0
uavs:
  - {start: [-16.5, 12.5], goal: [16.5, -2.5]}
  - {start: [-16.5, 7.5], goal: [16.5, -7.5]}
  - {start: [-16.5, 2.5], goal: [16.5, -12.5]}
  - {start: [-16.5, -2.5], goal: [16.5, 12.5]}
  - {start: [-16.5, -7.5], goal: [16.5, 7.5]}
  - {start: [-16.5, -12.5], goal: [16.5, 2.5]}
obstacles:
  - {polygon: [[-9.000, -1.500], [-7.000, -3.000], [-7.000, 0.500]], height: 3.0}
  - {polygon: [[-7.632, 5.327], [-4.168, 7.327], [-4.368, 7.673], [-7.832, 5.673]], height: 3.0}
  - {polygon: [[-2.854, -6.645], [-3.983, -5.800], [-5.136, -6.613], [-4.719, -7.961], [-3.308, -7.981]], height: 3.0}
  - {polygon: [[6.500, 5.000], [6.000, 5.866], [5.000, 5.866], [4.500, 5.000], [5.000, 4.134], [6.000, 4.134]], height: 3.0}
  - {polygon: [[8.631, -4.761], [8.582, -4.296], [8.108, -3.752], [7.338, -3.275], [6.477, -2.992], [5.756, -2.979], [5.369, -3.239], [5.418, -3.704], [5.892, -4.248], [6.662, -4.725], [7.523, -5.008], [8.244, -5.021]], height: 3.0}
  - {polygon: [[-2.500, 0.000], [-1.500, 0.000], [-1.500, 3.000], [-2.500, 3.000]], height: 3.0}
  - {polygon: [[-1.500, 0.000], [0.300, 0.000], [0.300, 1.000], [-1.500, 1.000]], height: 3.0}
  - {circle: {center: [9.5, 8.0], radius: 0.8}, height: 3.0}
  - {polygon: [[10.000, -9.500], [12.000, -11.000], [12.500, -8.000]], height: 3.0}
  - {polygon: [[-10.000, -8.000], [-11.000, -7.000], [-12.000, -8.000], [-11.000, -9.000]], height: 3.0}
  - {polygon: [[11.000, 1.000], [13.000, 1.500], [13.000, 3.500], [11.000, 4.000]], height: 3.0}
  - {polygon: [[-2.514, -10.353], [0.384, -11.130], [0.514, -10.647], [-2.384, -9.870]], height: 3.0}
dynamic_obstacles:
  - {circle: {radius: 0.5}, start: [2.0, -14.0], end: [2.0, 14.0], speed: 1.0, height: 3.0}
