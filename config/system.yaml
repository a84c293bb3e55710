# frontel system configuration: the bus, every channel, and one section per
# process under `services:`. Every key is checked: an unknown key or a bad
# value stops the process with the key's path in the message. Values left out
# keep the defaults that each process prints at start-up.

bus:
  # ttl=0: host only (LCM has no authentication; raise ttl deliberately for a
  # multi-host lab LAN). recv_buf_size: LCM 1.3.1 keeps the kernel's small
  # default socket buffer otherwise and drops messages around 1 MB.
  lcm_url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  heartbeat_period_s: 1.0
  chunk_size_bytes: 262144        # large payloads travel in pieces of at most this
  chunk_timeout_s: 5.0
  max_payload_bytes: 268435456
  max_pending_chunk_bytes: 536870912

channels:
  heartbeat: HEARTBEAT
  joint_state: JOINT_STATE
  arm_trajectory: ARM_TRAJECTORY
  arm_status: ARM_STATUS
  depth_raw: DEPTH_RAW
  depth_frame: DEPTH_FRAME
  poi_init: POI_INIT
  observe: OBSERVE
  tsdf_ack: TSDF_ACK
  map_delta: MAP_DELTA
  map_status: MAP_STATUS
  map_sync_request: MAP_SYNC_REQUEST
  map_sync_reply: MAP_SYNC_REPLY
  map_digest: MAP_DIGEST
  score_request: SCORE_REQUEST
  score_result: SCORE_RESULT
  collision_map: COLLISION_MAP
  task_command: TASK_COMMAND
  task_status: TASK_STATUS
  bus_probe: BUS_PROBE
  bus_probe_large: BUS_PROBE_LARGE
  bus_probe_reply: BUS_PROBE_REPLY

# The arm and its camera (frontel-sim, frontel-sensor, frontel-executive).
robot:
  urdf: robots/comau_smart_six.urdf      # relative to this file's folder
  base_link: base_link                   # the world frame W
  flange_link: link_6
  # X_FC, the camera in the flange frame: optical axis along the flange x
  # axis, image up along flange z, 5 cm ahead and 6 cm above the flange.
  hand_eye_position_m: [0.05, 0.0, 0.06]
  hand_eye_orientation_wxyz: [0.5, -0.5, 0.5, -0.5]

# Per-process parameters. Each process prints every value in effect at start-up.
services:
  frontel-sim:
    scene: scenes/scenario1.yaml   # relative to this file's folder
    joint_state_rate_hz: 100.0
    camera_enabled: true
    depth_encoding: raw            # raw (614 KB a frame, no CPU) or png (about 60 KB, about 7 ms)
    camera: {width: 640, height: 480, fx: 528.0, fy: 528.0, cx: 319.5, cy: 239.5,
             min_range_m: 0.5, max_range_m: 4.0, rate_hz: 30.0,
             noise: {enabled: true, seed: 1}}
  frontel-sensor:
    max_joint_state_gap_s: 0.05    # joint states around a frame must be this close to its exposure
    max_joint_speed_rad_s: 1.0     # frames taken while the arm moves faster are dropped
    bilateral: false
    output_encoding: raw
