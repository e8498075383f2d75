# The paper's experiment: two high-uncertainty rocks (sigma 0.1 m) leave a
# gap just below the straight line from start to goal. The cheapest route
# threads the gap, brushing the upper rock (rover-disc clearance 0.05 m on
# the line, 0.25 m = 2.5 sigma at the gap's centre); a detour about 5%
# longer passes above, in the neighbourhood of well-mapped rocks
# (sigma 0.02 m). Risk-neutral AO-RRT takes the gap; SCP can only move it
# to the gap's centre; risk-aware AO-RRT (alpha 0.01: RiskSDF margin
# 2.67 sigma, which closes the gap) takes the detour.
name: paper
description: a gap between two high-uncertainty rocks on the direct route; a short detour past well-mapped rocks
workspace: [8.0, 6.0]
robot: {radius: 0.2}
start: [0.5, 3.0, 0.0, 0.0, 0.0]
goal:  [7.5, 3.0, 0.0, 0.0, 0.0]
goal_tolerance: {position: 0.25}
obstacles:
  # the uncertain pair: surfaces at y = 3.25 and y = 2.35 (gap 0.9 m, centred at y = 2.8)
  - {circle: {center: [4.0, 3.40], radius: 0.15}, sigma: 0.1}
  - {circle: {center: [4.0, 1.90], radius: 0.45}, sigma: 0.1}
  # well-mapped rocks around the detour above
  - {polygon: [[1.9, 4.25], [2.6, 4.25], [2.6, 4.7], [1.9, 4.7]], sigma: 0.02}
  - {polygon: [[5.5, 4.2], [6.2, 4.3], [5.9, 4.8]], sigma: 0.02}
  - {circle: {center: [4.0, 4.95], radius: 0.3}, sigma: 0.02}
  # and below
  - {polygon: [[2.0, 1.2], [2.8, 1.2], [2.8, 1.7], [2.0, 1.7]], sigma: 0.03}
  - {circle: {center: [5.8, 1.3], radius: 0.3}, sigma: 0.03}
