# Scenario 1, modelled on Monica & Aleotti 2018, Sec. IV-A, Fig. 4-5: the arm
# base at the world origin (z up, reach 1.4 m) beside two tables, workspace
# about 2.5 x 2.5 m; three objects, one POI of radius 0.2 m on each.
# Table tops at 0.75 m, 0.6-1.1 m from the base. Format: services/sim/scene_loader.h.
name: scenario1
floor: {size: [3.4, 3.4]}
# The lab's walls, 1.7 m from the base: the camera sees them across the cell,
# so the initial scan carves the free space the arm moves through (depth
# pixels with no return carve nothing, as on a real sensor).
walls: {half_extent_m: [1.7, 1.7], height_m: 2.2}
tables:
  - {name: table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [0.85, 0.0, 0.0]}}
  - {name: table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [0.1, 0.85, 0.0]}}
objects:
  - name: mug
    mesh: {mug: {radius_m: 0.045, height_m: 0.10}}
    pose: {xyz: [0.80, -0.25, 0.75], rpy_deg: [0, 0, 135]}
  - name: l_block
    mesh: {l_block: {length_m: 0.16, height_m: 0.14, depth_m: 0.07, thickness_m: 0.03}}
    pose: {xyz: [0.85, 0.25, 0.75], rpy_deg: [0, 0, 200]}
  - name: bowl
    mesh: {bowl: {radius_m: 0.08, height_m: 0.06}}
    pose: {xyz: [0.20, 0.85, 0.75]}
pois:
  - {name: mug, center: [0.80, -0.25, 0.80], radius_m: 0.2}
  - {name: l_block, center: [0.85, 0.25, 0.82], radius_m: 0.2}
  - {name: bowl, center: [0.20, 0.85, 0.78], radius_m: 0.2}
