# Policy placement for maps/reroute.yaml: two routes round a lens, the shapes of
# maps/paper-policies.yaml (whose header explains them). Headings in degrees.
#
# U1..U8, GU: the northern route, tips about 1.15 m apart, turning at most 10 degrees per
#   link, from heading 20 to -20, 1.4 m north of the axis in the middle; L1..L8, GL: its
#   mirror image. Both start policies hold the start (0, 0) at rest 1.2 m behind their tips
#   (a_du 0.5, as S1 of the paper placement); GU and GL stop at the goal (10, 0).
# The two routes are 2.8 m apart in the middle: their outer footprints, grown by the robot
#   radius, leave a gap of about 1 m between them, so an obstacle can block one route and
#   not the other.
# Verified: `ballbotnav check-domains maps/reroute.yaml maps/reroute-policies.yaml --samples auto`
#   verifies every policy (lower bound >= 0.95 at 95 % confidence, the body's lean sampled in
#   +-1 deg, +-2 deg/s). Seed 0: the flow policies 0.953-0.971 after 100-800 samples, GU and GL
#   100 of 100 with outer_scale 2.0 (as the paper placement's stop policies); certificate of
#   the sequence 0.50.
defaults:
  ellipsoid: [0.6, 0.4, 0.4, 0.45]      # a_u, a_v [m], a_du, a_dv [m/s]
  cone_length: 1.0                      # h [m]
  outer_scale: 1.75
  speed: 0.35                           # exit speed of flow policies [m/s]
  goal_set: [0.08, 0.08]                # eps_p [m], eps_v [m/s]
policies:
  - {id: U1, type: flow, goal: [1.13, 0.41], heading: 20, ellipsoid: [0.6, 0.4, 0.5, 0.45]}
  - {id: U2, type: flow, goal: [2.21, 0.8], heading: 20}
  - {id: U3, type: flow, goal: [3.29, 1.2], heading: 20}
  - {id: U4, type: flow, goal: [4.42, 1.4], heading: 10}
  - {id: U5, type: flow, goal: [5.57, 1.4], heading: 0}
  - {id: U6, type: flow, goal: [6.7, 1.2], heading: -10}
  - {id: U7, type: flow, goal: [7.78, 0.8], heading: -20}
  - {id: U8, type: flow, goal: [8.87, 0.41], heading: -20}
  - {id: GU, type: stop, goal: [10, 0], heading: -20, ellipsoid: [0.6, 0.4, 0.6, 0.45], outer_scale: 2.0}
  - {id: L1, type: flow, goal: [1.13, -0.41], heading: -20, ellipsoid: [0.6, 0.4, 0.5, 0.45]}
  - {id: L2, type: flow, goal: [2.21, -0.8], heading: -20}
  - {id: L3, type: flow, goal: [3.29, -1.2], heading: -20}
  - {id: L4, type: flow, goal: [4.42, -1.4], heading: -10}
  - {id: L5, type: flow, goal: [5.57, -1.4], heading: 0}
  - {id: L6, type: flow, goal: [6.7, -1.2], heading: 10}
  - {id: L7, type: flow, goal: [7.78, -0.8], heading: 20}
  - {id: L8, type: flow, goal: [8.87, -0.41], heading: 20}
  - {id: GL, type: stop, goal: [10, 0], heading: 20, ellipsoid: [0.6, 0.4, 0.6, 0.45], outer_scale: 2.0}
