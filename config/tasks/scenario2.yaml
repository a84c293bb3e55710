# NBV task on scenario 2 (paper Sec. IV-A): the POIs are the scene's
# (config/scenes/scenario2.yaml, four POIs of different sizes); the paper's
# views, virtual sensor and stop rule as in scenario1.yaml.
scene: scenario2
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
