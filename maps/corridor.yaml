# A long corridor 1.2 m wide (map only: `ballbotnav place maps/corridor.yaml` places the
# policies). A hall at each end (4 m square) and, between them, 10 m of corridor from
# x = 4 to 14, y 1.4-2.6. The robot (0.37 m across) crosses from the west hall at rest to
# the east hall.
name: corridor
bounds: [0, 0, 18, 4]             # xmin, ymin, xmax, ymax [m]
start: {position: [1.5, 2.0], velocity: [0, 0]}
goal: {position: [16.5, 2.0], tolerance: 0.05}
obstacles:
  - id: south
    polygon: [[4.0, 0.0], [14.0, 0.0], [14.0, 1.4], [4.0, 1.4]]
  - id: north
    polygon: [[4.0, 2.6], [14.0, 2.6], [14.0, 4.0], [4.0, 4.0]]
