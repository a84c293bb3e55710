# Scenario 2, modelled on Monica & Aleotti 2018, Sec. IV-A, Fig. 5: the same
# cell as scenario 1 (arm base at the origin, two tables with tops at 0.75 m)
# with four groups of objects and four POIs of different sizes, one per group.
# Format: services/sim/scene_loader.h.
name: scenario2
floor: {size: [3.4, 3.4]}
# The lab's walls, 1.7 m from the base: the camera sees them across the cell,
# so the initial scan carves the free space the arm moves through (depth
# pixels with no return carve nothing, as on a real sensor).
walls: {half_extent_m: [1.7, 1.7], height_m: 2.2}
tables:
  - {name: table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [0.85, 0.0, 0.0]}}
  - {name: table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [0.1, 0.85, 0.0]}}
objects:
  # group 1: stacked boxes and a mug
  - name: boxes
    mesh: {stacked_boxes: {base_size: [0.14, 0.10, 0.05], count: 3}}
    pose: {xyz: [0.85, -0.30, 0.75], rpy_deg: [0, 0, 10]}
  - name: mug
    mesh: {mug: {}}
    pose: {xyz: [0.75, -0.12, 0.75], rpy_deg: [0, 0, 60]}
  # group 2: a shelf open towards the arm, a cylinder inside
  - name: shelf
    mesh: {shelf: {width_m: 0.36, depth_m: 0.18, height_m: 0.32}}
    pose: {xyz: [0.92, 0.28, 0.75], rpy_deg: [0, 0, 180]}
  - name: can
    mesh: {cylinder: {radius_m: 0.03, height_m: 0.10}}
    pose: {xyz: [0.92, 0.28, 0.765]}
  # group 3: a bowl and a ball on the left table
  - name: bowl
    mesh: {bowl: {}}
    pose: {xyz: [0.25, 0.85, 0.75]}
  - name: ball
    mesh: {sphere: {radius_m: 0.04}}
    pose: {xyz: [0.05, 0.80, 0.75]}
  # group 4: a small L-block alone
  - name: l_block
    mesh: {l_block: {length_m: 0.10, height_m: 0.08, depth_m: 0.05, thickness_m: 0.02}}
    pose: {xyz: [-0.20, 0.85, 0.75], rpy_deg: [0, 0, 90]}
pois:
  - {name: boxes_and_mug, center: [0.82, -0.22, 0.82], radius_m: 0.25}
  - {name: shelf, center: [0.92, 0.28, 0.91], radius_m: 0.30}
  - {name: bowl_and_ball, center: [0.15, 0.84, 0.79], radius_m: 0.20}
  - {name: l_block, center: [-0.20, 0.85, 0.79], radius_m: 0.12}
