# An office floor from a SLAM run: seven rooms off a 2 m corridor, 1.2 m doors, ragged walls, speckle and unseen space.
# Rendered (seed 16) by: python tools/render_floor_plan.py office maps/grids/office
image: office.pgm
mode: trinary
resolution: 0.05
origin: [-0.5, -0.5, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
