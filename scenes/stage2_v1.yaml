name: stage2
description: >
  Training stage 2 (paper §3.6, Fig. 3(b)): stage 1's twelve UAVs with thirteen obstacles: a
  1 m disc at the centre, where every straight path meets, and two rings of discs and squares.
provenance: >
  Starts and goals: Table 3, to the centimetre. The obstacle layout is reconstructed (Fig. 3(b)
  is not in the text; it shows "black objects of various shapes" amid the UAVs): discs and
  squares only, so that scene 3's triangles, walls and ellipses stay unseen in training. The
  rings lie between the diameters the UAVs fly (every 30 deg): the outer at 8 m on 15 + 60k deg,
  the inner at 4.5 m on 45 + 60k deg; every path must bend around the centre.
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
obstacles:
  - {circle: {center: [0.0, 0.0], radius: 1.0}, height: 3.0}
  - {circle: {center: [7.727, 2.071], radius: 0.8}, height: 3.0}
  - {polygon: [[2.566, 6.870], [2.928, 8.222], [1.576, 8.585], [1.213, 7.232]], height: 3.0}
  - {circle: {center: [-5.657, 5.657], radius: 0.8}, height: 3.0}
  - {polygon: [[-7.232, -1.213], [-8.585, -1.576], [-8.222, -2.928], [-6.870, -2.566]], height: 3.0}
  - {circle: {center: [-2.071, -7.727], radius: 0.8}, height: 3.0}
  - {polygon: [[4.667, -5.657], [5.657, -6.647], [6.647, -5.657], [5.657, -4.667]], height: 3.0}
  - {circle: {center: [3.182, 3.182], radius: 0.5}, height: 3.0}
  - {polygon: [[-0.552, 3.993], [-0.811, 4.959], [-1.777, 4.700], [-1.518, 3.734]], height: 3.0}
  - {circle: {center: [-4.347, 1.165], radius: 0.5}, height: 3.0}
  - {polygon: [[-3.182, -2.475], [-3.889, -3.182], [-3.182, -3.889], [-2.475, -3.182]], height: 3.0}
  - {circle: {center: [1.165, -4.347], radius: 0.5}, height: 3.0}
  - {polygon: [[3.734, -1.518], [4.700, -1.777], [4.959, -0.811], [3.993, -0.552]], height: 3.0}
dynamic_obstacles: []
