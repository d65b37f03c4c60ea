# Policy placement for map 'corridor', written by `ballbotnav place`
# (ballbotnav 0.1.0). Headings in degrees.
#
# Route: 15.00 m along the medial axis of the free space of the robot's centre (radius 0.185 m),
#   pulled taut and smoothed; narrowest passage 1.20 m wide at (4.00, 2.00), between south and north.
# Placed: 22 policies (21 flow, 1 stop, the goal's included), shapes scaled 0.5-1
#   from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds 0.175-0.35 m/s
#   (75 s at those speeds); each goal set lies in the next inner domain.
#   Every outer footprint, grown by the robot radius, clears the obstacles and walls by >= 0.060 m.
# Verified: no (placed with --samples 0).
map: corridor
policies:
  - {id: P01, type: flow, goal: [2.7, 2], heading: 0, speed: 0.35, ellipsoid: [0.6, 0.4, 0.5, 0.45], cone_length: 1, outer_scale: 1.75, goal_set: [0.08, 0.08]}
  - {id: P02, type: flow, goal: [3.763, 2], heading: 0, speed: 0.297, ellipsoid: [0.51, 0.34, 0.34, 0.383], cone_length: 0.85, outer_scale: 1.75, goal_set: [0.068, 0.068]}
  - {id: P03, type: flow, goal: [4.287, 2], heading: 0, speed: 0.245, ellipsoid: [0.42, 0.28, 0.28, 0.315], cone_length: 0.7, outer_scale: 1.75, goal_set: [0.056, 0.056]}
  - {id: P04, type: flow, goal: [4.862, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P05, type: flow, goal: [5.487, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P06, type: flow, goal: [6.112, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P07, type: flow, goal: [6.737, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P08, type: flow, goal: [7.362, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P09, type: flow, goal: [7.987, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P10, type: flow, goal: [8.613, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P11, type: flow, goal: [9.238, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P12, type: flow, goal: [9.863, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P13, type: flow, goal: [10.488, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P14, type: flow, goal: [11.113, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P15, type: flow, goal: [11.738, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P16, type: flow, goal: [12.363, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P17, type: flow, goal: [12.988, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P18, type: flow, goal: [13.613, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P19, type: flow, goal: [14.238, 2], heading: 0, speed: 0.175, ellipsoid: [0.3, 0.2, 0.2, 0.225], cone_length: 0.5, outer_scale: 1.75, goal_set: [0.04, 0.04]}
  - {id: P20, type: flow, goal: [14.988, 2], heading: 0, speed: 0.21, ellipsoid: [0.36, 0.24, 0.24, 0.27], cone_length: 0.6, outer_scale: 1.75, goal_set: [0.048, 0.048]}
  - {id: P21, type: flow, goal: [15.738, 2], heading: 0, speed: 0.21, ellipsoid: [0.36, 0.24, 0.24, 0.27], cone_length: 0.6, outer_scale: 1.75, goal_set: [0.048, 0.048]}
  - {id: G, type: stop, goal: [16.5, 2], heading: 0, ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1, outer_scale: 2, goal_set: [0.08, 0.08]}
