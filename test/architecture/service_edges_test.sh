#!/usr/bin/env bash
# Services meet only on the bus (DESIGN.md §5): no service includes another
# service's headers, and common/ and procman/ include none. The planner never
# sees the simulator: the executive includes nothing of common/sim_world
# (scenes, meshes, ground truth; its task file describes the cell).
#
#   test/architecture/service_edges_test.sh SOURCE_DIR
#
# Allowed besides a service's own headers: common (frontel/common, bus,
# map_model, robot, gl, sim_world), the LCM types, and the map sync client
# for replicas. KNOWN lists edges that are still there but should go: the
# test fails on any other edge, and on a KNOWN edge that is gone (so the
# list shrinks with the code and never hides a new one).
set -uo pipefail
source_dir=${1:?usage: service_edges_test.sh SOURCE_DIR}
cd "$source_dir" || exit 2

ALLOWED=(
  "scorer -> frontel/map/sync_client.h"  # the map sync client: what replicas share
  "scorer -> frontel/map/map_node.h"     # ... and its bus node
  "foxglove -> frontel/map/sync_client.h"  # frontel-foxglove's map replica (live)
  "foxglove -> frontel/map/map_node.h"     # ... and its bus node
)
# Edges still there that should go (none left: the map model and its
# codec moved to common, issue 16 item 2). A new one is FORBIDDEN, not known.
KNOWN=()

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
