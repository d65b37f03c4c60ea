# A moving obstacle crosses the planned route (docs/moving-obstacles.md). The robot goes
# from (0, 0) at rest along the x axis to (10.4, 0); M, a disc of 0.4 m (a person), walks
# north across the route at x = 5 at 0.25 m/s. Unhindered, the robot would reach x = 5 at
# about 14.5 s, just as M does (M's centre crosses y = 0 at 14.4 s): without looking ahead
# it collides (at 13.1 s). Looking 5 s ahead it sees M's sweep touch the footprint of E5 at
# 4.5 s, finds no unblocked path, waits in E2 (3.7 m short of M's track) and goes on at
# 19.4 s, once M has left the route: reached in 47 s, 2.7 m from M at the closest.
name: moving
bounds: [-1.5, -4, 12, 4]       # xmin, ymin, xmax, ymax [m]
start: {position: [0, 0], velocity: [0, 0]}
goal: {position: [10.4, 0], tolerance: 0.05}
obstacles:
  - id: M
    circle: {center: [5.0, -3.6], radius: 0.4}
    velocity: [0, 0.25]           # [m/s]; at time t the disc is centred at (5, -3.6 + 0.25 t)
