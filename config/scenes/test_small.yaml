# A tiny scene for CI: one table with a box and a mug, one POI.
name: test_small
floor: {size: [3.4, 3.4]}
# The lab's walls, 1.7 m from the base: the camera sees them across the cell,
# so the initial scan carves the free space the arm moves through (depth
# pixels with no return carve nothing, as on a real sensor).
walls: {half_extent_m: [1.7, 1.7], height_m: 2.2}
tables:
  - {name: table, size: [0.5, 0.8, 0.75], pose: {xyz: [0.85, 0.0, 0.0]}}
objects:
  - name: box
    mesh: {box: {size: [0.08, 0.12, 0.06]}}
    pose: {xyz: [0.85, -0.15, 0.75], rpy_deg: [0, 0, 20]}
  - name: mug
    mesh: {mug: {segments: 24}}
    pose: {xyz: [0.85, 0.15, 0.75]}
pois:
  - {name: objects, center: [0.85, 0.0, 0.80], radius_m: 0.2}
