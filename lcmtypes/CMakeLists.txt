# The pre-decode check generator (wire/README.md) comes first: frontel_lcm_types runs it.
add_subdirectory(wire)

# Every message of DESIGN.md §1-2 (package frontel). A .lcm file in this
# folder that is not listed here fails the build.
frontel_lcm_types(
  TARGET frontel_lcmtypes
  PACKAGE frontel
  DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  TYPES
    arm_status_t
    arm_stop_t
    base_move_t
    base_state_t
    bus_probe_t
    camera_intrinsics_t
    candidate_views_t
    chunk_t
    collision_map_t
    depth_frame_t
    depth_image_t
    heartbeat_t
    joint_state_t
    joint_trajectory_point_t
    joint_trajectory_t
    map_block_edit_t
    map_block_t
    map_delta_t
    map_digest_t
    map_region_t
    map_status_t
    map_sync_reply_t
    map_sync_request_t
    observe_t
    poi_init_t
    poi_t
    pose_t
    request_ack_t
    score_request_t
    score_result_t
    task_command_t
    task_status_t
    tsdf_status_t)

# The procman protocol (package procman_lcm, wire-compatible with
# ashuang/procman; the field layouts fix the fingerprints, see
# test/procman/procman_fingerprint_test.cc) plus info_sig_t and orders_sig_t,
# frontel's signature extension on their own channels.
frontel_lcm_types(
  TARGET procman_lcmtypes
  PACKAGE procman_lcm
  DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/procman_lcm"
  TYPES
    cmd_desired_t
    cmd_status_t
    cmd_t
    deputy_info_t
    discovery_t
    info_sig_t
    orders_sig_t
    orders_t
    output_t)
