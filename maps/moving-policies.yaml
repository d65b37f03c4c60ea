# Policy placement for maps/moving.yaml: one straight route, the shapes of
# maps/paper-policies.yaml (whose header explains them). Headings in degrees.
#
# E1..E8, G: tips 1.15 m apart along the x axis (G 1.15 m beyond E8), so that each goal set
#   lies in the next inner domain. The start (0, 0, at rest) lies in the cap of E1, 1.2 m
#   behind its tip; E1 and the stop policy G have a_du 0.6 (the start at rest, a velocity
#   0.35 m/s below E1's goal velocity, lies deep inside; a stop from the cone's base needs
#   the room).
#   G has outer_scale 2.0, as the paper placement's stop policies (converges in 0.948 of 2000
#   leaning samples with 1.75).
# Verified: `ballbotnav check-domains maps/moving.yaml maps/moving-policies.yaml --samples auto`
#   verifies every policy (lower bound >= 0.95 at 95 % confidence, the body's lean sampled in
#   +-1 deg, +-2 deg/s). Seed 0: lower bounds 0.953-0.966 after 100-800 samples (G 100 of
#   100); certificate of the sequence 0.55.
#
# The moving obstacle removes no domain (only static obstacles do): it blocks the domains
# its sweep over the look-ahead horizon touches, for as long as it does. Every outer
# footprint reaches 0.75 m ahead of its tip and 0.7 m to each side, so the route's domains,
# grown by the robot radius, cover the band |y| <= 0.885 m from x = -1.035 to 11.335 m.
defaults:
  ellipsoid: [0.6, 0.4, 0.4, 0.45]      # a_u, a_v [m], a_du, a_dv [m/s]
  cone_length: 1.0                      # h [m]
  outer_scale: 1.75
  speed: 0.35                           # exit speed of flow policies [m/s]
  goal_set: [0.08, 0.08]                # eps_p [m], eps_v [m/s]
policies:
  - {id: E1, type: flow, goal: [1.2, 0], heading: 0, ellipsoid: [0.6, 0.4, 0.6, 0.45]}
  - {id: E2, type: flow, goal: [2.35, 0], heading: 0}
  - {id: E3, type: flow, goal: [3.5, 0], heading: 0}
  - {id: E4, type: flow, goal: [4.65, 0], heading: 0}
  - {id: E5, type: flow, goal: [5.8, 0], heading: 0}
  - {id: E6, type: flow, goal: [6.95, 0], heading: 0}
  - {id: E7, type: flow, goal: [8.1, 0], heading: 0}
  - {id: E8, type: flow, goal: [9.25, 0], heading: 0}
  - {id: G, type: stop, goal: [10.4, 0], heading: 0, ellipsoid: [0.6, 0.4, 0.6, 0.45], outer_scale: 2.0}
