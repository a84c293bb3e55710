#!/usr/bin/env bash
# Services meet only on the bus (DESIGN.md §5): no service includes another
# service's headers, and common/ and procman/ include none. The planner never
# sees the simulator: the executive includes nothing of common/sim_world
# (scenes, meshes, ground truth; its task file describes the cell).
#
#   test/architecture/service_edges_test.sh SOURCE_DIR
#
# Allowed besides a service's own headers: common (frontel/common, robot, gl,
# sim_world), the LCM types, and the map sync client for replicas. KNOWN
# lists the edges that are still there (issue 16 removes them): the test
# fails on any other edge, and on a KNOWN edge that is gone (so the list
# shrinks with the code and never hides a new one).
set -uo pipefail
source_dir=${1:?usage: service_edges_test.sh SOURCE_DIR}
cd "$source_dir" || exit 2

ALLOWED=(
  "scorer -> frontel/map/sync_client.h"  # the map sync client: what replicas share
  "scorer -> frontel/map/map_node.h"     # ... and its bus node
  # frontel-tsdf fuse RUN.lcmlog poses DEPTH_RAW with frontel-sensor's own
  # core (no bus in it), so an offline fusion poses as the live sensor does.
  "tsdf -> frontel/sensor/frame_poser.h"
  "tsdf -> frontel/sensor/joint_state_buffer.h"
)
KNOWN=(
  "scorer -> frontel/map/snapshot.h"             # frontel-scorer image reads a map snapshot
  "tsdf -> frontel/map/map_service.h"            # the map's wire codec and store for deltas
  "tsdf -> frontel/map/map_store.h"
  "tsdf -> frontel/map/snapshot.h"               # frontel-tsdf fuse --snapshot
)

services=$(ls -d services/*/ | xargs -n1 basename)
service_re=$(echo $services | tr ' ' '|')
edges=$(
  for s in $services; do
    grep -rhoE "#include \"(services/($service_re)|frontel/($service_re))/[A-Za-z0-9_/]+\.h\"" "services/$s" |
      sed -E 's/#include "//; s/"$//' | sort -u | while read -r header; do
        owner=$(echo "$header" | sed -E 's#^(services/|frontel/)##; s#/.*##')
        [ "$owner" = "$s" ] || echo "$s -> $header"
      done
  done
  for room in common procman; do
    grep -rhoE "#include \"(services/($service_re)|frontel/($service_re))/[A-Za-z0-9_/]+\.h\"" "$room" |
      sed -E 's/#include "//; s/"$//' | sort -u | sed "s#^#$room -> #"
  done
)

failures=0
contains() {
  local needle=$1
  shift
  for x in "$@"; do [ "$x" = "$needle" ] && return 0; done
  return 1
}
while read -r edge; do
  [ -n "$edge" ] || continue
  contains "$edge" "${ALLOWED[@]}" && continue
  if contains "$edge" "${KNOWN[@]}"; then
    echo "known    $edge"
  else
    echo "FORBIDDEN $edge: services meet only on the bus (a message, or a function in common)"
    failures=$((failures + 1))
  fi
done <<<"$edges"
for known in "${KNOWN[@]}"; do
  if ! grep -qxF "$known" <<<"$edges"; then
    echo "GONE     $known: remove it from KNOWN in $0"
    failures=$((failures + 1))
  fi
done
for header in $(grep -rhoE '#include "frontel/sim_world/[A-Za-z0-9_/]+\.h"' services/executive | sed -E 's/#include "//; s/"$//' | sort -u); do
  echo "FORBIDDEN executive -> $header: the planner never sees the simulator (the task file describes the cell)"
  failures=$((failures + 1))
done
echo "service_edges_test: $(grep -c . <<<"$edges") cross-service includes, ${#KNOWN[@]} known (issue 16), $failures failures"
[ "$failures" -eq 0 ]
