#!/usr/bin/env bash
# scripts/frame_cycles.sh on a made-up tsdf log with known answers: the
# cycle table, the moving share, and the stale drops that came within 250 ms
# after a shift (the frames that arrived while the volume shifted).
set -euo pipefail
src=${1:?usage: frame_cycles_test.sh SOURCE_DIR}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/logs"
cat > "$dir/logs/tsdf.log" <<'LOG'
[frontel-tsdf 10:00:00.000 W] dropped 1: DEPTH_FRAME: stale frame dropped (fusion is behind)
[frontel-tsdf 10:00:01.000 I] frame 9: volume shifted in 300.0 ms (CPU 290.0): extraction 60.0, out 100.0, move 1.0, in 80.0; point cloud 10 voxels
[frontel-tsdf 10:00:01.050 I] frame 9: the shift's delta published in 50.0 ms
[frontel-tsdf 10:00:01.052 W] dropped 2: DEPTH_FRAME: stale frame dropped (fusion is behind)
[frontel-tsdf 10:00:01.290 W] dropped 1: DEPTH_FRAME: stale frame dropped (fusion is behind)
[frontel-tsdf 10:00:01.310 W] dropped 1: DEPTH_FRAME: stale frame dropped (fusion is behind)
[frontel-tsdf 10:00:02.000 I] OBSERVE 7: frames since the last OBSERVE: moving 20 received, 15 fused, 5 dropped, 40.0 ms per frame fused (CPU 38.0), 1 shifts in 300.0 ms; at rest 10 received, 3 fused, 0 dropped, 7 skipped, 30.0 ms per frame fused (CPU 29.0)
LOG
out=$(bash "$src/scripts/frame_cycles.sh" "$dir")
echo "$out"
fail() { echo "frame_cycles_test: $1" >&2; exit 1; }
grep -q '^| 1 | 20 | 15 | 5 | 40.0 (38.0) | 10 | 3 | 0 | 7 | 30.0 (29.0) |$' <<<"$out" || fail "the cycle's row"
grep -q '^moving: 75.0 % of the frames fused; at rest: 100.0 %' <<<"$out" || fail "the shares"
grep -q '^dropped as stale: 5 frames, 3 of them within 250 ms after a shift' <<<"$out" || fail "the drops after a shift"
echo "frame_cycles_test: ok"
