# The CI-sized NBV task of test/executive/nbv_bus_test: scene test_small (one
# table, a box and a mug, one POI), few views, a small virtual sensor.
task_id: e2e_small
scene: test_small
# The cell as the robot knows it: config/scenes/test_small.yaml's POI,
# table and floor (test/sim/task_scene_test checks they agree within 1 mm).
pois:
  - {name: objects, center: [0.85, 0.0, 0.80], radius_m: 0.2}
fixtures:
  floor_z_m: 0.0
  boxes:
    - {name: table, size: [0.5, 0.8, 0.75], center: [0.85, 0.0, 0.375]}
method: srp
max_iterations: 3
views: {radius_m: 0.6, num_latitudes: 4, num_longitudes: 8, num_rolls: 4, min_latitude_rad: 0.0}
virtual_camera: {width: 160, height: 120, f_px: 132.0}
observe_frames: 2
# The predefined scan before the POI is cleared (paper Sec. IV-A): across
# the cell at the walls (carving the space the arm moves through), over the
# table, straight down at the floor in front of the base, and back to the
# start (`frontel-executive camera-pose Q..` shows where the camera is).
initial_scan_rad:
  - [-0.7, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [0.0, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [0.7, -0.3, -0.9, 0.0, 1.5, 0.0]
  - [0.4, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [-0.4, -0.6, -0.6, 0.0, 1.9, 0.0]
  - [0.0, -0.3, -0.3, 0.0, 2.2, 0.0]
  - [0.0, -0.3, -0.3, 0.0, 1.64, 0.0]
# The arm's own cell: nothing stands there, though no camera looks at it.
known_free:
  - {min: [-0.6, -0.6, 0.0], max: [0.45, 0.6, 2.0]}
