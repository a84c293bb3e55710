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
# Line: "... OBSERVE <id>: frames since the last OBSERVE: moving R received, F fused, D dropped[, S skipped]
#        [, M ms per frame fused (CPU C)]; at rest (the same)". The numbers are found by the word after them.
awk '
  function field(text, word,    re, m) {
    re = "[0-9.]+ " word
    if (match(text, re)) { m = substr(text, RSTART, RLENGTH); sub(/ .*/, "", m); return m + 0 }
    return 0
  }
  function ms(text,    m) {
    if (match(text, /[0-9.]+ ms per frame fused \(CPU [0-9.]+\)/)) {
      m = substr(text, RSTART, RLENGTH); gsub(/[^0-9. ]/, "", m); split(m, v, / +/)
      last_ms = v[1]; last_cpu = v[2]
      return sprintf("%.1f (%.1f)", v[1], v[2])
    }
    last_ms = 0; last_cpu = 0
    return "-"
  }
  # Each stale drop, and whether it came within 250 ms after a shift (its
  # "delta published" line): the frames that arrived while the volume shifted.
  function clock(text,    m, v) {
    if (!match(text, / [0-9][0-9]:[0-9][0-9]:[0-9][0-9][.][0-9]+ /)) return -1
    m = substr(text, RSTART + 1, RLENGTH - 2); split(m, v, ":")
    return v[1] * 3600 + v[2] * 60 + v[3]
  }
  /the shift.s delta published/ { shift_t = clock($0) }
  /stale frame dropped/ {
    n = 1
    if (match($0, /\] dropped [0-9]+:/)) { n = substr($0, RSTART + 10, RLENGTH - 11) + 0 }
    drops += n
    t = clock($0)
    if (shift_t != "" && t >= 0 && t - shift_t >= 0 && t - shift_t <= 0.25) after_shift += n
  }
  /frames since the last OBSERVE: moving/ {
    line = $0
    sub(/.*frames since the last OBSERVE: moving /, "", line)
    split(line, part, "; at rest ")
    mr = field(part[1], "received"); mf = field(part[1], "fused,"); md = field(part[1], "dropped")
    rr = field(part[2], "received"); rf = field(part[2], "fused,"); rd = field(part[2], "dropped")
    rs = field(part[2], "skipped")
    if (mf == 0) mf = field(part[1], "fused"); if (rf == 0) rf = field(part[2], "fused")
    rows++
    if (rows == 1) {
      print "| OBSERVE | moving: received | fused | dropped | ms per fused frame (CPU) | at rest: received | fused | dropped | skipped | ms per fused frame (CPU) |"
      print "|---|---|---|---|---|---|---|---|---|---|"
    }
    mms = ms(part[1]); if (last_ms > 0) { wm += mf * last_ms; cm += mf * last_cpu; nm += mf }
    rms = ms(part[2]); if (last_ms > 0) { wr += rf * last_ms; cr += rf * last_cpu; nr += rf }
    printf "| %d | %d | %d | %d | %s | %d | %d | %d | %d | %s |\n", rows, mr, mf, md, mms, rr, rf, rd, rs, rms
    tmr += mr; tmf += mf; tmd += md; trr += rr; trf += rf; trd += rd; trs += rs
  }
  END {
    if (rows == 0) { print "frame_cycles: no OBSERVE lines in the log" > "/dev/stderr"; exit 1 }
    printf "| all %d | %d | %d | %d | %s | %d | %d | %d | %d | %s |\n", rows, tmr, tmf, tmd,
      (wm > 0 ? sprintf("%.1f (%.1f)", wm / nm, cm / nm) : "-"), trr, trf, trd, trs,
      (wr > 0 ? sprintf("%.1f (%.1f)", wr / nr, cr / nr) : "-")
    printf "\nmoving: %.1f %% of the frames fused; at rest: %.1f %% (skipped frames not counted)\n",
      tmr ? 100 * tmf / tmr : 100, (trr - trs) ? 100 * trf / (trr - trs) : 100
    printf "\ndropped as stale: %d frames, %d of them within 250 ms after a shift (the frames that came during it)\n",
      drops, after_shift
  }' "${logs[@]}"
