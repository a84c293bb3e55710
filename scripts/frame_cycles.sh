#!/usr/bin/env bash
# The tsdf's frames per cycle (from one OBSERVE to the next), read from its
# log in a run folder (the sheriff's --output-dir): does fusion keep up with
# the camera? Prints a markdown table, one row per OBSERVE, and the totals.
#   scripts/frame_cycles.sh RUN_DIR_OR_TSDF_LOG
# In a run folder: logs/tsdf.log (the sheriff's --output-dir, as the demo
# keeps it) or else logs/frontel-tsdf-<pid>.log (FRONTEL_LOG_DIR, as bench
# chaos keeps them; one per start, read oldest first).
set -euo pipefail
src=${1:?usage: frame_cycles.sh RUN_DIR_OR_TSDF_LOG}
logs=("$src")
if [ -d "$src" ]; then
  if [ -f "$src/logs/tsdf.log" ]; then
    logs=("$src/logs/tsdf.log")
  else
    mapfile -t logs < <(ls -tr "$src"/logs/frontel-tsdf-*.log 2> /dev/null)
  fi
fi
[ ${#logs[@]} -gt 0 ] && [ -f "${logs[0]}" ] || { echo "frame_cycles: no tsdf log in $src" >&2; exit 2; }
# Line: "... OBSERVE <id>: frames since the last OBSERVE: moving R received, F fused, D dropped[, S skipped];
#        at rest R received, F fused, D dropped[, S skipped]"
awk '
  /frames since the last OBSERVE: moving/ {
    line = $0
    sub(/.*frames since the last OBSERVE: moving /, "", line)
    split(line, part, "; at rest ")
    n = split(part[1], m, /[ ,]+/); split(part[2], r, /[ ,]+/)
    mr = m[1]; mf = m[3]; md = m[5]
    rr = r[1]; rf = r[3]; rd = r[5]; rs = (r[7] == "" ? 0 : r[7])
    rows++
    if (rows == 1) {
      print "| OBSERVE | moving: received | fused | dropped | at rest: received | fused | dropped | skipped |"
      print "|---|---|---|---|---|---|---|---|"
    }
    printf "| %d | %d | %d | %d | %d | %d | %d | %d |\n", rows, mr, mf, md, rr, rf, rd, rs
    tmr += mr; tmf += mf; tmd += md; trr += rr; trf += rf; trd += rd; trs += rs
  }
  END {
    if (rows == 0) { print "frame_cycles: no OBSERVE lines in the log" > "/dev/stderr"; exit 1 }
    printf "| all %d | %d | %d | %d | %d | %d | %d | %d |\n", rows, tmr, tmf, tmd, trr, trf, trd, trs
    printf "\nmoving: %.1f %% of the frames fused; at rest: %.1f %% (skipped frames not counted)\n",
      tmr ? 100 * tmf / tmr : 100, (trr - trs) ? 100 * trf / (trr - trs) : 100
  }' "${logs[@]}"
