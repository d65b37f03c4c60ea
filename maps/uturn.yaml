# A U-turn round the end of a warehouse rack (map only: `ballbotnav place maps/uturn.yaml`
# places the policies). Two aisles 2 m wide run east-west either side of a rack (1 m deep,
# 8 m long, from x = 0 to 8); the robot goes east along the southern aisle, round the
# rack's end (3 m of room beyond it) and back west along the northern aisle, to rest
# opposite where it started.
name: uturn
bounds: [-1, 0, 11, 5]            # xmin, ymin, xmax, ymax [m]
start: {position: [1.0, 1.0], velocity: [0, 0]}
goal: {position: [1.0, 4.0], tolerance: 0.05}
obstacles:
  - id: rack
    polygon: [[-1.0, 2.0], [8.0, 2.0], [8.0, 3.0], [-1.0, 3.0]]
