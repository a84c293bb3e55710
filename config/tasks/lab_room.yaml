# NBV task in the lab room (issue 20, config/scenes/lab_room.yaml): twelve
# POIs of radius 0.12-0.30 m in four work cells, served from four stations
# of the arm's mobile base. At each station in turn the arm goes to
# travel_rad, the base moves (BASE_MOVE), the arm scans the cell
# (initial_scan_rad, the joint positions of scenario 1's scan, in the base
# frame), POI_INIT clears the POIs the station serves (those reachable from
# it: min_reachable_viewpoints), then views until the station's stop rule
# (best gain below 0.002 m^2, max_views, or no feasible view); the map,
# the TSDF volume and its shifts carry over. max_iterations bounds the views
# over all stations.
scene: lab_room
# The room as the robot knows it (test/sim/task_scene_test checks these
# numbers against the scene's within 1 mm): POIs and the tables, in W.
pois:
  - {name: mug, center: [-1.0, -1.85, 0.8], radius_m: 0.15}
  - {name: l_block, center: [-0.95, -1.35, 0.82], radius_m: 0.2}
  - {name: bowl, center: [-1.6, -0.75, 0.78], radius_m: 0.18}
  - {name: boxes_and_mug, center: [2.02, -0.78, 0.82], radius_m: 0.25}
  - {name: shelf_can, center: [1.52, -0.68, 0.91], radius_m: 0.3}
  - {name: bowl_and_ball, center: [0.96, -1.45, 0.79], radius_m: 0.2}
  - {name: tall_can, center: [1.0, 1.85, 0.84], radius_m: 0.16}
  - {name: shelf_block, center: [0.9, 1.35, 0.92], radius_m: 0.28}
  - {name: small_l_block, center: [1.6, 0.75, 0.79], radius_m: 0.12}
  - {name: stack, center: [-2.05, 0.8, 0.81], radius_m: 0.18}
  - {name: big_ball, center: [-1.55, 0.75, 0.82], radius_m: 0.15}
  - {name: mug_3, center: [-0.95, 1.4, 0.8], radius_m: 0.13}
fixtures:
  floor_z_m: 0.0
  boxes:
    - {name: s1_table_front, size: [0.5, 1.0, 0.75], center: [-0.95, -1.6, 0.375], rpy_deg: [0, 0, 0]}
    - {name: s1_table_left, size: [1.0, 0.5, 0.75], center: [-1.7, -0.75, 0.375], rpy_deg: [0, 0, 0]}
    - {name: s2_table_front, size: [0.5, 1.0, 0.75], center: [1.8, -0.75, 0.375], rpy_deg: [0, 0, 90]}
    - {name: s2_table_left, size: [1.0, 0.5, 0.75], center: [0.95, -1.5, 0.375], rpy_deg: [0, 0, 90]}
    - {name: s3_table_front, size: [0.5, 1.0, 0.75], center: [0.95, 1.6, 0.375], rpy_deg: [0, 0, 180]}
    - {name: s3_table_left, size: [1.0, 0.5, 0.75], center: [1.7, 0.75, 0.375], rpy_deg: [0, 0, 180]}
    - {name: s4_table_front, size: [0.5, 1.0, 0.75], center: [-1.8, 0.75, 0.375], rpy_deg: [0, 0, 270]}
    - {name: s4_table_left, size: [1.0, 0.5, 0.75], center: [-0.95, 1.5, 0.375], rpy_deg: [0, 0, 270]}
stations:
  - {name: s1, base_xyz: [-1.8, -1.6, 0.0], base_rpy_deg: [0, 0, 0], max_views: 2}
  - {name: s2, base_xyz: [1.8, -1.6, 0.0], base_rpy_deg: [0, 0, 90], max_views: 2}
  - {name: s3, base_xyz: [1.8, 1.6, 0.0], base_rpy_deg: [0, 0, 180], max_views: 2}
  - {name: s4, base_xyz: [-1.8, 1.6, 0.0], base_rpy_deg: [0, 0, 270], max_views: 2}
# The arm folded up over its base while the base drives (every station's
# initial scan starts from here).
travel_rad: [0.0, -0.3, -0.3, 0.0, 1.64, 0.0]
min_reachable_viewpoints: 12
# frontel-tsdf's COLLISION_MAP over the whole room (scripts/run_folder.sh
# writes it into the run's system configuration): the planner takes space
# outside the map for free.
collision_workspace: {min: [-4.0, -3.0, -0.1], max: [4.0, 3.0, 1.6]}
method: srp                  # srp | rcp | rcv (./frontel demo --method M)
max_iterations: 8
min_gain_m2: 0.002
min_gain_voxels: 237
views: {radius_m: 0.8, num_latitudes: 10, num_longitudes: 12, num_rolls: 8}
virtual_camera: {width: 560, height: 540, f_px: 528.0, min_range_m: 0.5, max_range_m: 4.0}
observe_frames: 3
# Each station's scan (in its base frame, as scenario 1's): across the cell
# in five directions, over each table from above, straight down in front of
# the base, back to travel_rad.
initial_scan_rad:
  - [-0.8, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [0.0, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [0.8, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [1.57, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [2.3, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [1.6, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [1.1, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [1.34, -0.3, -0.3, 0.0, 1.64, 0.0]
  - [1.34, -0.3, -0.3, 0.0, 2.2, 0.0]
  - [0.3, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [-0.3, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [0.0, -0.3, -0.3, 0.0, 2.2, 0.0]
  - [0.0, -0.3, -0.3, 0.0, 1.64, 0.0]
# Space known to be empty, in W: the arm's own cell at each station (no
# camera on its wrist sees it).
known_free:
  - {min: [-2.4, -2.2, 0.0], max: [-1.35, -1.05, 2.0]}   # the arm's own cell at s1
  - {min: [1.25, -2.2, 0.0], max: [2.4, -1.15, 2.0]}   # the arm's own cell at s2
  - {min: [1.35, 1.05, 0.0], max: [2.4, 2.2, 2.0]}   # the arm's own cell at s3
  - {min: [-2.4, 1.15, 0.0], max: [-1.25, 2.2, 2.0]}   # the arm's own cell at s4
