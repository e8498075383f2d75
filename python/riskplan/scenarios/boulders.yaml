name: boulders
description: a field of boulders with mixed uncertainty (far ones more uncertain)
workspace: [8.0, 6.0]
robot: {radius: 0.2}
start: [0.5, 0.5, 0.785, 0.0, 0.0]
goal:  [7.4, 5.4, 0.785, 0.0, 0.0]
goal_tolerance: {position: 0.25}
obstacles:
  - {circle: {center: [1.8, 1.6], radius: 0.35}, sigma: 0.05}
  - {circle: {center: [3.2, 1.0], radius: 0.3}, sigma: 0.06}
  - {polygon: [[2.6, 2.6], [3.4, 2.4], [3.6, 3.1], [2.9, 3.4]], sigma: 0.1}
  - {circle: {center: [4.6, 2.2], radius: 0.4}, sigma: 0.15}
  - {polygon: [[4.2, 3.8], [5.0, 3.6], [5.1, 4.3], [4.4, 4.5]], sigma: 0.2}
  - {circle: {center: [6.2, 3.4], radius: 0.35}, sigma: 0.25}
  - {circle: {center: [1.6, 4.2], radius: 0.45}, sigma: 0.2}
  - {polygon: [[6.0, 4.8], [6.7, 4.7], [6.5, 5.3]], sigma: 0.3}
  - {circle: {center: [5.8, 1.2], radius: 0.3}, sigma: 0.2}
