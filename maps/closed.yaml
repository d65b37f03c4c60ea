# An unreachable goal: it lies inside a closed room (four walls, no door), so
# `ballbotnav place maps/closed.yaml` exits 1 and says why (no policy file is written).
name: closed
bounds: [0, 0, 10, 8]             # xmin, ymin, xmax, ymax [m]
start: {position: [1.5, 1.5], velocity: [0, 0]}
goal: {position: [7.0, 5.0], tolerance: 0.05}
obstacles:
  - id: wall-south
    polygon: [[5.0, 3.0], [9.0, 3.0], [9.0, 3.2], [5.0, 3.2]]
  - id: wall-north
    polygon: [[5.0, 6.8], [9.0, 6.8], [9.0, 7.0], [5.0, 7.0]]
  - id: wall-west
    polygon: [[5.0, 3.2], [5.2, 3.2], [5.2, 6.8], [5.0, 6.8]]
  - id: wall-east
    polygon: [[8.8, 3.2], [9.0, 3.2], [9.0, 6.8], [8.8, 6.8]]
