name: corridor
description: a narrow, well-mapped gap in a wall versus a wide detour around an uncertain boulder
workspace: [6.0, 4.0]
robot: {radius: 0.2}
start: [0.5, 2.0, 0.0, 0.0, 0.0]
goal:  [5.5, 2.0, 0.0, 0.0, 0.0]
goal_tolerance: {position: 0.2, heading: 0.5}
obstacles:
  - {polygon: [[2.8, 0.0], [3.2, 0.0], [3.2, 1.65], [2.8, 1.65]], sigma: 0.03}
  - {polygon: [[2.8, 2.35], [3.2, 2.35], [3.2, 3.1], [2.8, 3.1]], sigma: 0.03}
  - {circle: {center: [4.3, 3.3], radius: 0.3}, sigma: 0.25}
