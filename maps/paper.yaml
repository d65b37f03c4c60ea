# The scenario of the paper's Sec. V (Fig. 4a, 5): from (0, 0) at rest to (10, 10), around
# two obstacles that block the straight line.
name: paper
bounds: [-2, -2, 12, 12]        # xmin, ymin, xmax, ymax [m]
start: {position: [0, 0], velocity: [0, 0]}
goal: {position: [10, 10], tolerance: 0.05}
obstacles:
  - id: A
    polygon: [[2.0, 3.1], [3.2, 2.3], [4.3, 3.6], [3.0, 4.6]]
  - id: B
    circle: {center: [6.8, 7.0], radius: 0.8}
