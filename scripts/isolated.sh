#!/usr/bin/env bash
# Runs a command inside a private network namespace whose only interface is
# loopback, with a multicast route, so LCM's UDP multicast never leaves it
# (DESIGN.md §8). Used by `frontel isolated`, the bus tests and the demo.
#
#   scripts/isolated.sh CMD [ARGS...]
#
# Never falls back to the host network: if no namespace can be made, it says
# why and exits 97.
set -euo pipefail

if [ $# -eq 0 ]; then
  echo "usage: frontel isolated CMD [ARGS...]" >&2
  exit 2
fi

# /proc/self/net/dev lists the interfaces of our own network namespace
# (/sys/class/net may show the host's).
only_loopback() {
  local ifaces
  ifaces=$(awk -F: 'NR > 2 { gsub(/ /, "", $1); print $1 }' /proc/self/net/dev)
  [ "$ifaces" = "lo" ]
}

# Already inside one (e.g. a test run by `frontel isolated ctest`): run as is.
if [ "${FRONTEL_ISOLATED:-}" = "1" ] && only_loopback; then
  exec "$@"
fi

setup='ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo'
inner="$setup || { echo 'frontel isolated: cannot configure loopback multicast in the namespace' >&2; exit 97; }
export FRONTEL_ISOLATED=1
exec \"\$@\""

if [ "$(id -u)" -eq 0 ]; then
  unshare_args=(-n)
else
  unshare_args=(-r -n)  # an unprivileged user namespace maps us to root inside
fi
if ! unshare "${unshare_args[@]}" true 2>/tmp/frontel-unshare.$$; then
  reason=$(cat /tmp/frontel-unshare.$$ 2>/dev/null || true)
  rm -f /tmp/frontel-unshare.$$
  cat >&2 <<MSG
frontel isolated: cannot create a private network namespace (unshare ${unshare_args[*]}: ${reason:-failed}).
LCM multi-process runs must stay off the host network here (DESIGN.md §8), so
nothing was run. Run as root, or enable unprivileged user namespaces
(sysctl kernel.unprivileged_userns_clone=1).
MSG
  exit 97
fi
rm -f /tmp/frontel-unshare.$$
exec unshare "${unshare_args[@]}" -- bash -c "$inner" frontel-isolated "$@"
