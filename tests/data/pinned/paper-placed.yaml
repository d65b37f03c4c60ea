# Policy placement for map 'paper', written by `ballbotnav place`
# (ballbotnav 0.1.0). Headings in degrees.
#
# Route: 15.15 m along the medial axis of the free space of the robot's centre (radius 0.185 m),
#   pulled taut and smoothed; narrowest passage 4.57 m wide at (3.54, 1.38), between A and the bounds.
# Placed: 13 policies (12 flow, 1 stop, the goal's included), shapes scaled 0.7-1
#   from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds 0.245-0.35 m/s
#   (45 s at those speeds); each goal set lies in the next inner domain.
#   Every outer footprint, grown by the robot radius, clears the obstacles and walls by >= 0.114 m.
# Verified: no (placed with --samples 0).
map: paper
policies:
  - {id: P01, type: flow, goal: [1.119, 0.433], heading: 21.17, speed: 0.35, ellipsoid: [0.6, 0.4, 0.5, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P02, type: flow, goal: [2.284, 0.887], heading: 21.32, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P03, type: flow, goal: [3.448, 1.342], heading: 22.72, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P04, type: flow, goal: [4.571, 1.89], heading: 27.63, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P05, type: flow, goal: [5.66, 2.503], heading: 31.78, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P06, type: flow, goal: [6.681, 3.222], heading: 39.18, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P07, type: flow, goal: [7.58, 4.088], heading: 48.94, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P08, type: flow, goal: [8.313, 5.099], heading: 58.96, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P09, type: flow, goal: [8.875, 6.214], heading: 67.02, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P10, type: flow, goal: [9.303, 7.388], heading: 72.33, speed: 0.35, ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P11, type: flow, goal: [9.6, 8.408], heading: 74.94, speed: 0.297, ellipsoid: [0.51, 0.34, 0.34, 0.383], cone_length: 0.85, outer_scale: 1.75, goal_set: [0.068, 0.068]}
  - {id: P12, type: flow, goal: [9.818, 9.255], heading: 76.04, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: G, type: stop, goal: [10, 10], heading: 76.32, ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1, outer_scale: 2, goal_set: [0.08, 0.08]}
