# Policy placement for maps/paper.yaml, after the paper's Fig. 4a. Headings in degrees.
#
# S1..S12, G1: the route south-east of both obstacles, turning at most 10 degrees per link so
#   that each goal set lies well inside the next inner domain (velocity box included).
# N1..N12, G2: the mirror route north-west of them; N6 hugs obstacle A, is removed, and the
#   chain is broken there.
# D1, D2: the naive straight line to the goal, through obstacle B: both removed.
# The start (0, 0, at rest) lies in the caps of S1 and N1, 1.2 m behind their tips, so the
# ball's initial backward roll stays inside the domain.
defaults:
  ellipsoid: [0.6, 0.5, 0.6, 0.45]   # a_u, a_v [m], a_du, a_dv [m/s]
  cone_length: 1.0                   # h [m]
  outer_scale: 1.25
  speed: 0.3                         # exit speed of flow policies [m/s]
  goal_set: [0.05, 0.05]             # eps_p [m], eps_v [m/s]
policies:
  - {id: S1, type: flow, goal: [1.18, 0.21], heading: 10}
  - {id: S2, type: flow, goal: [2.29, 0.51], heading: 20}
  - {id: S3, type: flow, goal: [3.33, 0.99], heading: 30}
  - {id: S4, type: flow, goal: [4.28, 1.65], heading: 40}
  - {id: S5, type: flow, goal: [5.12, 2.43], heading: 45}
  - {id: S6, type: flow, goal: [5.94, 3.24], heading: 45}
  - {id: S7, type: flow, goal: [6.75, 4.05], heading: 45}
  - {id: S8, type: flow, goal: [7.56, 4.87], heading: 45}
  - {id: S9, type: flow, goal: [8.34, 5.72], heading: 50}
  - {id: S10, type: flow, goal: [9.00, 6.66], heading: 60}
  - {id: S11, type: flow, goal: [9.49, 7.70], heading: 70}
  - {id: S12, type: flow, goal: [9.78, 8.81], heading: 80}
  # Stop policies: a short cone with wide velocity axes. Within d of the tip the speed must stay
  # below (a_du / h) d, and a smooth stop approaches its tip with v ~ d^(3/4): a_du / h of
  # 2.5 1/s lets the plan slow down inside D' until it is in the goal set.
  - {id: G1, type: stop, goal: [10, 10], heading: 80, cone_length: 0.6, ellipsoid: [0.8, 0.6, 1.5, 1.0]}
  - {id: N1, type: flow, goal: [0.21, 1.18], heading: 80}
  - {id: N2, type: flow, goal: [0.51, 2.29], heading: 70}
  - {id: N3, type: flow, goal: [0.99, 3.33], heading: 60}
  - {id: N4, type: flow, goal: [1.65, 4.28], heading: 50}
  - {id: N5, type: flow, goal: [2.43, 5.12], heading: 45}
  - {id: N6, type: flow, goal: [3.34, 5.84], heading: 45}
  - {id: N7, type: flow, goal: [4.05, 6.75], heading: 45}
  - {id: N8, type: flow, goal: [4.87, 7.56], heading: 45}
  - {id: N9, type: flow, goal: [5.72, 8.34], heading: 40}
  - {id: N10, type: flow, goal: [6.66, 9.00], heading: 30}
  - {id: N11, type: flow, goal: [7.70, 9.49], heading: 20}
  - {id: N12, type: flow, goal: [8.81, 9.78], heading: 10}
  - {id: G2, type: stop, goal: [10, 10], heading: 10, cone_length: 0.6, ellipsoid: [0.8, 0.6, 1.5, 1.0]}
  - {id: D1, type: flow, goal: [6.30, 6.30], heading: 45}
  - {id: D2, type: flow, goal: [7.50, 7.50], heading: 45}
