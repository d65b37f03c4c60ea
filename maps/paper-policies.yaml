# Policy placement for maps/paper.yaml, after the paper's Fig. 4a. Headings in degrees.
#
# Placement
# S1..S12, G1: the route south-east of both obstacles, tips about 1.15 m apart, turning at most
#   10 degrees per link, so that each goal set lies inside the next inner domain (velocity box
#   included; `ballbotnav check-domains` shows the links) and in no later one (removing S7
#   breaks the chain).
# N1..N12, G2: the mirror route north-west of them; N6 hugs obstacle A, is removed, and the
#   chain is broken there.
# D1, D2: the naive straight line to the goal, through obstacle B: both removed.
# The start (0, 0, at rest) lies in the caps of S1 and N1, 1.2 m behind their tips, a velocity
#   0.35 m/s below their goal velocity; they have a_du 0.5 so that it lies well inside (gauge
#   0.77, against 0.94 with 0.4). With 0.6 (gauge 0.67) they converge less (0.955-0.965).
#
# Verified: `ballbotnav check-domains maps/paper.yaml maps/paper-policies.yaml --samples auto`
# (states drawn uniformly in D with the body's lean in +-1 deg and lean rate in +-2 deg/s per
# axis; a run converges when it reaches G without leaving D') verifies every kept policy: its
# exact lower bound on the convergence probability is at least 0.95 at 95 % confidence over
# the sequential rule's looks. Seed 0: 7300 samples in all, 100-800 per policy (flow rates
# 0.98-1.0); the sequence's certificate (union bound) is 0.31.
# - Stop policies have outer_scale 2.0: with 1.75 and the sampled lean G1 converges in 0.948
#   of 2000 samples (undecided), with 2.0 in 200 of 200. Flow policies at 2.0 gain little
#   (0.985 -> 0.98-1.0) and would crowd N5 (clearance 0.087 m), so they keep 1.75.
#
# Shapes, measured with `check-domains --samples 200 --upright` (before the lean was sampled).
# Every kept policy converges in 0.965-1.0 of the samples.
# - D' is D scaled by outer_scale about the axis point 1 m behind the tip, so it surrounds
#   the cone too (at the tip it still admits 0.75 of D's widest cross-section). Below 1.75
#   the rate drops (0.87 at 1.5): tracking errors near the tip leave D'.
# - Velocity half-widths: runs are lost when they start in the cone near its boundary with a
#   lateral offset; correcting it needs a lateral speed that a narrow a_dv forbids. a_dv 0.45
#   with a_v 0.4 converges in 0.985 against 0.96 for a_dv 0.35 with a_v 0.45.
# - goal_set 0.08: with 0.05 a flow run that is 6 cm or 6 cm/s off at its tip misses G and
#   is lost (0.92 against 0.96 for the same shape).
# - Stop policies keep a_du 0.6: a stop from the cone's base with 0.4 m/s along the axis needs
#   the room (0.975 against 0.87 with a_du 0.4).
# - speed 0.35 m/s keeps every switch of the chain within 20 % of the exit speed.
defaults:
  ellipsoid: [0.6, 0.4, 0.4, 0.45]      # a_u, a_v [m], a_du, a_dv [m/s]
  cone_length: 1.0                      # h [m]
  outer_scale: 1.75
  speed: 0.35                           # exit speed of flow policies [m/s]
  goal_set: [0.08, 0.08]                # eps_p [m], eps_v [m/s]
policies:
  - {id: S1, type: flow, goal: [1.18, 0.21], heading: 10, ellipsoid: [0.6, 0.4, 0.5, 0.45]}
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
  - {id: G1, type: stop, goal: [10, 10], heading: 80, ellipsoid: [0.6, 0.4, 0.6, 0.45], outer_scale: 2.0}
  - {id: N1, type: flow, goal: [0.21, 1.18], heading: 80, ellipsoid: [0.6, 0.4, 0.5, 0.45]}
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
  - {id: G2, type: stop, goal: [10, 10], heading: 10, ellipsoid: [0.6, 0.4, 0.6, 0.45], outer_scale: 2.0}
  - {id: D1, type: flow, goal: [6.30, 6.30], heading: 45}
  - {id: D2, type: flow, goal: [7.50, 7.50], heading: 45}
