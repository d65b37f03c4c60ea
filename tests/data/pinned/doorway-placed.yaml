# Policy placement for map 'doorway', written by `ballbotnav place`
# (ballbotnav 0.1.0). Headings in degrees.
#
# Route: 9.56 m along the medial axis of the free space of the robot's centre (radius 0.185 m),
#   pulled taut and smoothed; narrowest passage 1.20 m wide at (6.05, 3.00), between wall-south and wall-north.
# Placed: 11 policies (10 flow, 1 stop, the goal's included), shapes scaled 0.42-1
#   from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds 0.147-0.35 m/s
#   (36 s at those speeds); each goal set lies in the next inner domain.
#   Every outer footprint, grown by the robot radius, clears the obstacles and walls by >= 0.098 m.
# Verified: no (placed with --samples 0).
map: doorway
policies:
  - {id: P01, type: flow, goal: [2.633, 1.896], heading: 19.29, speed: 0.35, ellipsoid: [0.6, 0.4, 0.5, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P02, type: flow, goal: [3.812, 2.309], heading: 19.29, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P03, type: flow, goal: [4.815, 2.66], heading: 19.29, speed: 0.297, ellipsoid: [0.51, 0.34, 0.34, 0.383], cone_length: 0.85, outer_scale: 1.75, goal_set: [0.068, 0.068]}
  - {id: P04, type: flow, goal: [5.575, 2.926], heading: 17.35, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P05, type: flow, goal: [6.253, 3], heading: 0, speed: 0.21, ellipsoid: [0.36, 0.24, 0.24, 0.27], cone_length: 0.6, outer_scale: 1.75, goal_set: [0.048, 0.048]}
  - {id: P06, type: flow, goal: [6.694, 3], heading: 1.44, speed: 0.147, ellipsoid: [0.252, 0.168, 0.168, 0.189], cone_length: 0.42, outer_scale: 1.833, goal_set: [0.034, 0.034]}
  - {id: P07, type: flow, goal: [7.248, 3.121], heading: 21.81, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P08, type: flow, goal: [7.944, 3.401], heading: 22.16, speed: 0.21, ellipsoid: [0.36, 0.24, 0.24, 0.27], cone_length: 0.6, outer_scale: 1.75, goal_set: [0.048, 0.048]}
  - {id: P09, type: flow, goal: [8.752, 3.736], heading: 22.9, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P10, type: flow, goal: [9.728, 4.157], heading: 23.75, speed: 0.297, ellipsoid: [0.51, 0.34, 0.34, 0.383], cone_length: 0.85, outer_scale: 1.75, goal_set: [0.068, 0.068]}
  - {id: G, type: stop, goal: [10.5, 4.5], heading: 24, ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1, outer_scale: 2, goal_set: [0.08, 0.08]}
