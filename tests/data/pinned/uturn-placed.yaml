# Policy placement for map 'uturn', written by `ballbotnav place`
# (ballbotnav 0.1.0). Headings in degrees.
#
# Route: 18.10 m along the medial axis of the free space of the robot's centre (radius 0.185 m),
#   pulled taut and smoothed; narrowest passage 2.01 m wide at (8.12, 1.03), between rack and the bounds.
# Placed: 18 policies (15 flow, 3 stop, the goal's included), shapes scaled 0.5-1
#   from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds 0.175-0.35 m/s
#   (59 s at those speeds); each goal set lies in the next inner domain.
#   Every outer footprint, grown by the robot radius, clears the obstacles and walls by >= 0.056 m.
# Verified: no (placed with --samples 0).
map: uturn
policies:
  - {id: P01, type: flow, goal: [2.2, 1.003], heading: 0.12, speed: 0.35, ellipsoid: [0.6, 0.4, 0.5, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P02, type: flow, goal: [3.45, 1.005], heading: 0.12, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P03, type: flow, goal: [4.7, 1.008], heading: 0.12, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P04, type: flow, goal: [5.95, 1.01], heading: 0.12, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P05, type: flow, goal: [7.012, 1.013], heading: 0.12, speed: 0.297, ellipsoid: [0.51, 0.34, 0.34, 0.383], cone_length: 0.85, outer_scale: 1.75, goal_set: [0.068, 0.068]}
  - {id: P06, type: flow, goal: [7.702, 1.014], heading: 0.12, speed: 0.21, ellipsoid: [0.36, 0.24, 0.24, 0.27], cone_length: 0.6, outer_scale: 1.75, goal_set: [0.048, 0.048]}
  - {id: P07, type: stop, goal: [8.424, 1.108], heading: 0.12, ellipsoid: [0.42, 0.28, 0.42, 0.315], cone_length: 0.7, outer_scale: 2, goal_set: [0.056, 0.056]}
  - {id: P08, type: flow, goal: [8.946, 1.733], heading: 50.18, speed: 0.245, ellipsoid: [0.42, 0.28, 0.42, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P09, type: flow, goal: [8.985, 2.465], heading: 90, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P10, type: stop, goal: [8.921, 3.35], heading: 90, ellipsoid: [0.51, 0.34, 0.51, 0.383], cone_length: 0.85, outer_scale: 2, goal_set: [0.068, 0.068]}
  - {id: P11, type: flow, goal: [7.993, 3.987], heading: 145.53, speed: 0.35, ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P12, type: flow, goal: [6.843, 3.991], heading: 179.84, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P13, type: flow, goal: [5.593, 3.994], heading: 179.87, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P14, type: flow, goal: [4.343, 3.996], heading: 179.9, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P15, type: flow, goal: [3.093, 3.998], heading: 179.93, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P16, type: flow, goal: [2.288, 3.999], heading: 179.95, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P17, type: flow, goal: [1.713, 3.999], heading: 179.95, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: G, type: stop, goal: [1, 4], heading: 179.96, ellipsoid: [0.51, 0.34, 0.51, 0.383], cone_length: 0.85, outer_scale: 2, goal_set: [0.068, 0.068]}
