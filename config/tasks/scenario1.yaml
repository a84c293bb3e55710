# NBV task on scenario 1 (paper Sec. IV-A): three POIs of radius 0.2 m on
# the objects of config/scenes/scenario1.yaml, the paper's
# 960 views per POI at 0.8 m, 560x540 at F = 528, stop below 0.002 m^2
# (SRP/RCP) or 237 voxels (RCV), or after 10 views.
scene: scenario1              # the simulated world of `./frontel demo` (frontel-sim, frontel-eval)
# The cell as the robot knows it, written out here because the executive
# never reads the simulator's scene: the POIs and the fixed obstacles the
# planner keeps the arm out of (boxes by centre and edges, the floor's top).
# They are the numbers of config/scenes/scenario1.yaml, which frontel-sim and
# frontel-eval load (test/sim/task_scene_test checks they agree within 1 mm).
pois:
  - {name: mug, center: [0.80, -0.25, 0.80], radius_m: 0.2}
  - {name: l_block, center: [0.85, 0.25, 0.82], radius_m: 0.2}
  - {name: bowl, center: [0.20, 0.85, 0.78], radius_m: 0.2}
fixtures:
  floor_z_m: 0.0
  boxes:
    - {name: table_front, size: [0.5, 1.0, 0.75], center: [0.85, 0.0, 0.375]}
    - {name: table_left, size: [1.0, 0.5, 0.75], center: [0.1, 0.85, 0.375]}
method: srp                  # srp | rcp | rcv (./frontel demo --method M)
max_iterations: 10
min_gain_m2: 0.002
min_gain_voxels: 237
views: {radius_m: 0.8, num_latitudes: 10, num_longitudes: 12, num_rolls: 8}
virtual_camera: {width: 560, height: 540, f_px: 528.0, min_range_m: 0.5, max_range_m: 4.0}
observe_frames: 3
# The predefined scan of the cell before the POIs are cleared (paper Sec.
# IV-A): across the cell at the walls in five directions (carving the space
# the arm moves through), over each table from above, straight down in front
# of the base, and back to the start. `frontel-executive camera-pose Q..`
# prints where the camera is for a joint position.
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
# The arm's own cell: nothing stands there, though no camera looks at it.
known_free:
  - {min: [-0.6, -0.6, 0.0], max: [0.45, 0.55, 2.0]}
