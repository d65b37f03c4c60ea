# Policy placement for maps/paper.yaml, after the paper's Fig. 4a. Headings in degrees.
#
# Placement
# S1..S12, G1: the route south-east of both obstacles, tips about 1.15 m apart, turning at most
#   10 degrees per link, so that each goal set lies inside the next inner domain (velocity box
#   included; `ballbotnav check-domains` shows the links).
# N1..N12, G2: the mirror route north-west of them; N6 hugs obstacle A, is removed, and the
#   chain is broken there.
# D1, D2: the naive straight line to the goal, through obstacle B: both removed.
# The start (0, 0, at rest) lies in the caps of S1 and N1, 1.2 m behind their tips (gauge 0.69),
#   so the ball's initial backward roll stays inside the domain.
#
# Why the shapes are what they are (measured with `check-domains --samples`, which runs each
# policy alone from states drawn uniformly in D and counts the runs that reach G without
# leaving D'):
# - D' is D scaled about the tip, so in the cone (d <= h) D' and D are the same set: no margin
#   at all. A run is lost when its plan or its tracking touches the boundary there, and the
#   Bezier the policy plans cannot shrink its error as fast as the cone narrows (zero initial
#   acceleration; the robot must lean before it can turn). Almost every lost run is one whose
#   plan is infeasible from the start. Domains that are mostly cone converge in under half of
#   the samples whatever their proportions (0.44 for h = 1 m, [0.6, 0.5, 0.6, 0.45]). So the
#   cone is short (8 cm) and D is nearly all cap.
# - All the losses that remain start within about 0.5 m of the tip. There the lean limit (5 deg,
#   0.73 m/s^2) leaves too little time to remove a lateral or velocity error before the tip;
#   from 0.6 m back, every sample converges. A cap fattest at its front puts many samples there,
#   so the cap is long (1.75 m): the rate grows by about 0.3 per e-fold of a_u. It cannot be
#   much longer. Each goal set must lie in the next domain only (removing S7 must break the
#   chain), the footprints must stay clear of A, B and the bounds, and a longer cap hands over
#   earlier and faster (below).
# - outer_scale 1.5: more barely helps, since D' gains room only behind the cone. The outer
#   footprints are 2.75 m long; 1.75 would already remove N5, and 2 would bring S4 within 0.3 m
#   of obstacle A.
# - Velocity half-widths hardly change the rate (a_du from 0.08 to 0.32 gives the same), but
#   they set what the chain survives: with a_du = a_dv = 0.3 m/s, a 20 N push of 0.5 s (about
#   0.2 m/s) in any direction stays inside the domains; with 0.15 / 0.23 half of those pushes
#   end lost.
# - speed 0.35 m/s: a flow policy hands over as soon as the state enters the next D, about
#   0.7 m before its own tip with caps this long, while its plan is still cruising at 1.05-1.2
#   times the exit speed. 0.35 keeps every switch within 20 % of the exit speed (0.36-0.41
#   m/s). At 0.3 m/s, 6 of the 11 flow switches come above 0.36 m/s. Slower exit speeds
#   converge better (0.9 at 0.17 m/s) but never reach their exit speed between tips.
# - The goal-set size does not matter for flow policies (their errors have gone by the tip).
# - S1, N1 hold the start at rest, a velocity 0.35 m/s below their goal velocity, so they have
#   a_du = 0.7 and a longer cone (0.4 m); outer_scale 1.25 keeps their footprints in the bounds.
# - Stop policies: a planned stop reaches its tip with v = 4 d / (time to go) (v ~ d^(3/4)), so
#   the slope a_du / h of the stop cone must be steep. Here it is 11 1/s (6 cm cone,
#   a_du = 0.65): 0.8 of the samples converge, against 0.05 for a 0.6 m cone with
#   a_du = 1.5. With a 4 cm cone the robot reaches the goal too fast, drifts past the tip after
#   touching G and is lost.
# Even so, about 0.6 of the samples converge for flow policies and 0.8 for stop policies, well
# below the 0.95 the check asks for: with D' scaled about the tip no placement gets there.
defaults:
  ellipsoid: [1.75, 0.36, 0.3, 0.3]     # a_u, a_v [m], a_du, a_dv [m/s]
  cone_length: 0.08                     # h [m]
  outer_scale: 1.5
  speed: 0.35                           # exit speed of flow policies [m/s]
  goal_set: [0.05, 0.05]                # eps_p [m], eps_v [m/s]
policies:
  - {id: S1, type: flow, goal: [1.18, 0.21], heading: 10, cone_length: 0.4, ellipsoid: [1.7, 0.36, 0.7, 0.3], outer_scale: 1.25}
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
  - {id: G1, type: stop, goal: [10, 10], heading: 80, cone_length: 0.06, ellipsoid: [1.9, 0.35, 0.65, 0.3]}
  - {id: N1, type: flow, goal: [0.21, 1.18], heading: 80, cone_length: 0.4, ellipsoid: [1.7, 0.36, 0.7, 0.3], outer_scale: 1.25}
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
  - {id: G2, type: stop, goal: [10, 10], heading: 10, cone_length: 0.06, ellipsoid: [1.9, 0.35, 0.65, 0.3]}
  - {id: D1, type: flow, goal: [6.30, 6.30], heading: 45}
  - {id: D2, type: flow, goal: [7.50, 7.50], heading: 45}
