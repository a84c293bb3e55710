# Sourced by scripts/demo.sh and scripts/bench_chaos.sh: prepares a run
# folder and the environment the process sets of config/procman read
# (FRONTEL_CONFIG, FRONTEL_SCENE, FRONTEL_TASK, FRONTEL_METHOD,
# FRONTEL_RUN_DIR, FRONTEL_LCM_URL).
#
#   frontel_prepare_run TASK_FILE METHOD RUN_DIR FAST MAX_ITERATIONS SEED [SYSTEM_YAML]
#
# TASK_FILE: a task (config/tasks/*.yaml); its `scene:` names
# config/scenes/SCENE.yaml. METHOD: srp, rcp, rcv, random or oracle ("" = the
# task's). FAST 1: a 256^3 TSDF volume (5.8 mm voxels) instead of the
# paper's 512^3 (2.9 mm). MAX_ITERATIONS, SEED: "" keeps the task's.
# SYSTEM_YAML: the system configuration (default config/system.yaml).
# The task runs from a copy in the run folder, so options never touch the
# repository's files. A run folder is replaced only if a run made it (its
# marker) or it is empty. Needs ROOT and BIN set.

frontel_prepare_run() {
  local task=$1 method=$2 run_dir=$3 fast=$4 max_iterations=$5 seed=$6 system=${7:-$ROOT/config/system.yaml}
  [ -f "$task" ] || { echo "no task file $task" >&2; return 2; }
  [ -f "$system" ] || { echo "no system configuration $system" >&2; return 2; }
  if [ -z "$method" ]; then method=$(sed -n 's/^method: *\([a-z]*\).*/\1/p' "$task"); method=${method:-srp}; fi
  case $method in srp|rcp|rcv|random|oracle) ;; *) echo "method must be srp, rcp, rcv, random or oracle" >&2; return 2 ;; esac
  if [ -n "$seed" ] && [[ ! $seed =~ ^[0-9]+$ ]]; then echo "seed must be a non-negative integer" >&2; return 2; fi
  if [ -n "$max_iterations" ] && [[ ! $max_iterations =~ ^[1-9][0-9]*$ ]]; then
    echo "max iterations must be a positive integer" >&2; return 2
  fi
  local scene
  scene=$(sed -n 's/^scene: *\([A-Za-z0-9_.\/-]*\).*/\1/p' "$task")
  [ -f "$ROOT/config/scenes/$scene.yaml" ] || { echo "task $task: no scene config/scenes/$scene.yaml" >&2; return 2; }

  export FRONTEL_RUN_DIR=$run_dir
  if [ -d "$FRONTEL_RUN_DIR" ] && [ -n "$(ls -A "$FRONTEL_RUN_DIR")" ] && [ ! -f "$FRONTEL_RUN_DIR/.frontel-run" ]; then
    echo "$FRONTEL_RUN_DIR is not empty and not a run folder; refusing to replace it" >&2; return 2
  fi
  rm -rf "$FRONTEL_RUN_DIR"
  mkdir -p "$FRONTEL_RUN_DIR/map"
  touch "$FRONTEL_RUN_DIR/.frontel-run"
  export FRONTEL_METHOD=$method FRONTEL_SCENE=$ROOT/config/scenes/$scene.yaml
  export FRONTEL_CONFIG=$system
  # A task whose arm works beyond the system's collision workspace (a room
  # on a mobile base) names the box frontel-tsdf's COLLISION_MAP must cover.
  local workspace_min workspace_max
  workspace_min=$(sed -n 's/^collision_workspace: *{min: *\(\[[^]]*\]\), *max: *\[[^]]*\]}.*/\1/p' "$task")
  workspace_max=$(sed -n 's/^collision_workspace: *{min: *\[[^]]*\], *max: *\(\[[^]]*\]\)}.*/\1/p' "$task")
  if [ "$fast" = 1 ] || [ -n "$workspace_min" ]; then
    # The same system with a coarser TSDF volume and/or the task's collision workspace.
    FRONTEL_CONFIG=$FRONTEL_RUN_DIR/system.yaml
    local edits=(-e "s|^\(  urdf: \)robots/|\1$ROOT/config/robots/|")
    if [ "$fast" = 1 ]; then
      edits+=(-e 's/^\(      resolution: \)512/\1256/' -e 's/^\(      voxel_m: \)0.0029/\10.0058/')
    fi
    if [ -n "$workspace_min" ]; then
      edits+=(-e "s/^\(      workspace_min_W: \).*/\1$workspace_min/" -e "s/^\(      workspace_max_W: \).*/\1$workspace_max/")
    fi
    sed "${edits[@]}" "$system" > "$FRONTEL_CONFIG"
  fi
  export FRONTEL_LCM_URL
  FRONTEL_LCM_URL=$("$BIN/frontel-bustool" url --config "$FRONTEL_CONFIG")
  export FRONTEL_TASK
  FRONTEL_TASK=$FRONTEL_RUN_DIR/$(basename "$task")
  cp "$task" "$FRONTEL_TASK"
  [ -z "$max_iterations" ] || sed -i "s/^max_iterations: .*/max_iterations: $max_iterations/" "$FRONTEL_TASK"
  if [ -n "$seed" ]; then sed -i '/^seed:/d' "$FRONTEL_TASK"; echo "seed: $seed" >> "$FRONTEL_TASK"; fi
  FRONTEL_SCENE_NAME=$scene
}
