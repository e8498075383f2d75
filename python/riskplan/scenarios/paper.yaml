# The paper's setting: two high-uncertainty boulders flank the direct route
# from start to goal; a longer detour passes low-uncertainty obstacles.
name: paper
description: two high-uncertainty obstacles flank the direct route; low-uncertainty detours above and below
workspace: [8.0, 6.0]
robot: {radius: 0.2}
start: [0.6, 3.0, 0.0, 0.0, 0.0]
goal:  [7.4, 3.0, 0.0, 0.0, 0.0]
goal_tolerance: {position: 0.25}
obstacles:
  # the uncertain pair around the straight line (gap 0.6 m between surfaces)
  - {circle: {center: [4.0, 3.65], radius: 0.35}, sigma: 0.3}
  - {circle: {center: [4.0, 2.35], radius: 0.35}, sigma: 0.3}
  # well-mapped rocks along the detours
  - {polygon: [[2.3, 4.6], [3.0, 4.6], [3.0, 5.1], [2.3, 5.1]], sigma: 0.04}
  - {polygon: [[5.0, 4.7], [5.8, 4.5], [5.7, 5.2]], sigma: 0.04}
  - {polygon: [[2.4, 0.8], [3.2, 0.8], [3.2, 1.3], [2.4, 1.3]], sigma: 0.05}
  - {circle: {center: [5.4, 1.1], radius: 0.3}, sigma: 0.05}
