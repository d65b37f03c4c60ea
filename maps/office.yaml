# An office floor from a SLAM run: seven rooms off a 2 m corridor; the ballbot drives from the
# lab, through two 1.2 m doorways, to the third office (map only: `ballbotnav place
# maps/office.yaml` places the policies). The workspace is the occupancy grid
# grids/office.yaml (a map_server YAML and its PGM, rendered with a laser map's flaws by
# tools/render_floor_plan.py): ragged walls, single-cell speckle, unknown space outside the
# scan and behind a cabinet, which is an obstacle like the walls.
name: office
occupancy: {map: grids/office.yaml, unknown: obstacle}
start: {position: [3.5, 2.5], velocity: [0, 0]}
goal: {position: [13.0, 9.0], tolerance: 0.05}
