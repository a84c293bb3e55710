# A lab room of 8 x 6 x 3 m (issue 20): four work cells along its long
# walls, each a pair of tables (tops at 0.75 m) with objects of different
# sizes, some in small shelves, and two tall bookshelves against the walls.
# The arm stands on a mobile base that config/tasks/lab_room.yaml sets down
# at four stations, one per cell (s1..s4: base at (+-1.8, +-1.6) m, facing
# yaw 0, 90, 180, 270 deg); each cell's tables and objects are placed
# around its station as scenario 1 / 2's cell is around the fixed base.
# W is the room's: its centre on the floor, z up; the base starts at W,
# between the cells. Format: services/sim/scene_loader.h.
name: lab_room
floor: {size: [8.0, 6.0]}
walls: {half_extent_m: [4.0, 3.0], height_m: 3.0}
tables:
  - {name: s1_table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [-0.95, -1.6, 0.0], rpy_deg: [0, 0, 0]}}
  - {name: s1_table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [-1.7, -0.75, 0.0], rpy_deg: [0, 0, 0]}}
  - {name: s2_table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [1.8, -0.75, 0.0], rpy_deg: [0, 0, 90]}}
  - {name: s2_table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [0.95, -1.5, 0.0], rpy_deg: [0, 0, 90]}}
  - {name: s3_table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [0.95, 1.6, 0.0], rpy_deg: [0, 0, 180]}}
  - {name: s3_table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [1.7, 0.75, 0.0], rpy_deg: [0, 0, 180]}}
  - {name: s4_table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [-1.8, 0.75, 0.0], rpy_deg: [0, 0, 270]}}
  - {name: s4_table_left, size: [1.0, 0.5, 0.75], pose: {xyz: [-0.95, 1.5, 0.0], rpy_deg: [0, 0, 270]}}
objects:
  # tall bookshelves against the long walls, between the cells (background)
  - name: bookshelf_north
    mesh: {shelf: {width_m: 1.2, depth_m: 0.3, height_m: 1.8, board_m: 0.02, inner_boards: 4}}
    pose: {xyz: [0.0, 2.8, 0.0], rpy_deg: [0, 0, 270]}
  - name: bookshelf_south
    mesh: {shelf: {width_m: 1.2, depth_m: 0.3, height_m: 1.8, board_m: 0.02, inner_boards: 4}}
    pose: {xyz: [0.0, -2.8, 0.0], rpy_deg: [0, 0, 90]}
  # cell of station s1
  - name: mug
    mesh: {mug: {radius_m: 0.045, height_m: 0.10}}
    pose: {xyz: [-1.0, -1.85, 0.75], rpy_deg: [0, 0, 135]}
  - name: l_block
    mesh: {l_block: {length_m: 0.16, height_m: 0.14, depth_m: 0.07, thickness_m: 0.03}}
    pose: {xyz: [-0.95, -1.35, 0.75], rpy_deg: [0, 0, 200]}
  - name: bowl
    mesh: {bowl: {radius_m: 0.08, height_m: 0.06}}
    pose: {xyz: [-1.6, -0.75, 0.75], rpy_deg: [0, 0, 0]}
  # cell of station s2
  - name: boxes
    mesh: {stacked_boxes: {base_size: [0.14, 0.10, 0.05], count: 3}}
    pose: {xyz: [2.1, -0.75, 0.75], rpy_deg: [0, 0, 100]}
  - name: mug_2
    mesh: {mug: {}}
    pose: {xyz: [1.92, -0.85, 0.75], rpy_deg: [0, 0, 150]}
  - name: shelf_small
    mesh: {shelf: {width_m: 0.36, depth_m: 0.18, height_m: 0.32}}
    pose: {xyz: [1.52, -0.68, 0.75], rpy_deg: [0, 0, 270]}
  - name: can
    mesh: {cylinder: {radius_m: 0.03, height_m: 0.10}}
    pose: {xyz: [1.52, -0.68, 0.765], rpy_deg: [0, 0, 90]}
  - name: bowl_2
    mesh: {bowl: {}}
    pose: {xyz: [0.95, -1.35, 0.75], rpy_deg: [0, 0, 90]}
  - name: ball
    mesh: {sphere: {radius_m: 0.04}}
    pose: {xyz: [1.0, -1.55, 0.75], rpy_deg: [0, 0, 90]}
  # cell of station s3
  - name: tall_can
    mesh: {cylinder: {radius_m: 0.04, height_m: 0.18}}
    pose: {xyz: [1.0, 1.85, 0.75], rpy_deg: [0, 0, 180]}
  - name: shelf_books
    mesh: {shelf: {width_m: 0.40, depth_m: 0.20, height_m: 0.35}}
    pose: {xyz: [0.9, 1.35, 0.75], rpy_deg: [0, 0, 0]}
  - name: block_in_shelf
    mesh: {l_block: {length_m: 0.10, height_m: 0.08, depth_m: 0.05, thickness_m: 0.02}}
    pose: {xyz: [0.9, 1.35, 0.765], rpy_deg: [0, 0, 270]}
  - name: small_l_block
    mesh: {l_block: {length_m: 0.10, height_m: 0.08, depth_m: 0.05, thickness_m: 0.02}}
    pose: {xyz: [1.6, 0.75, 0.75], rpy_deg: [0, 0, 210]}
  # cell of station s4
  - name: stack
    mesh: {stacked_boxes: {base_size: [0.12, 0.12, 0.06], count: 2}}
    pose: {xyz: [-2.05, 0.8, 0.75], rpy_deg: [0, 0, 295]}
  - name: big_ball
    mesh: {sphere: {radius_m: 0.07}}
    pose: {xyz: [-1.55, 0.75, 0.75], rpy_deg: [0, 0, 270]}
  - name: mug_3
    mesh: {mug: {radius_m: 0.04, height_m: 0.09}}
    pose: {xyz: [-0.95, 1.4, 0.75], rpy_deg: [0, 0, 180]}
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
