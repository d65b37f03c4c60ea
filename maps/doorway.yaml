# Two rooms joined by a 1.2 m doorway (map only: `ballbotnav place maps/doorway.yaml` places
# the policies). The west room spans x 0-6, the east room x 6.2-12, both y 0-6; the wall
# between them (x 6-6.2) has a doorway from y 2.4 to 3.6. The robot (0.37 m across) goes
# from the west room's south-west corner area at rest to the east room's north-east area.
name: doorway
bounds: [0, 0, 12.2, 6]           # xmin, ymin, xmax, ymax [m]
start: {position: [1.5, 1.5], velocity: [0, 0]}
goal: {position: [10.5, 4.5], tolerance: 0.05}
obstacles:
  - id: wall-south
    polygon: [[6.0, 0.0], [6.2, 0.0], [6.2, 2.4], [6.0, 2.4]]
  - id: wall-north
    polygon: [[6.0, 3.6], [6.2, 3.6], [6.2, 6.0], [6.0, 6.0]]
