# A moving obstacle blocks the planned route and the robot reroutes (docs/moving-obstacles.md).
# Two routes lead from (0, 0) at rest to (10, 0) round a lens, 2.8 m apart in the
# middle (maps/reroute-policies.yaml); A* picks the northern one. C, a disc of 0.3 m, comes
# west along it at 0.3 m/s. At the first look (t = 0) C's 5 s sweep blocks the northern
# route's last domains, and D* Lite repairs the path onto the southern route: reached in
# 30.4 s, never closer to C than 2.2 m. Blind to C (`look_ahead=None`) the robot keeps to
# the northern route and meets C at 12.7 s.
name: reroute
bounds: [-2, -3, 12, 3]         # xmin, ymin, xmax, ymax [m]
start: {position: [0, 0], velocity: [0, 0]}
goal: {position: [10, 0], tolerance: 0.05}
obstacles:
  - id: C
    circle: {center: [8.5, 1.3], radius: 0.3}
    velocity: [-0.3, 0]         # [m/s]; at time t the disc is centred at (8.5 - 0.3 t, 1.3)
