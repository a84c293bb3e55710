#!/usr/bin/env bash
# CI's short bench_scale (the full one is `./frontel bench scale`): two small
# maps, a lossy sync, SRP and two shards; the JSON must hold every key with
# sane values. Runs inside the private network namespace (ctest: isolated.sh).
# SRP's exact hull culling (issue 18) draws no cell of the 50 k map (0 of
# 38 400 there: none may matter to the volume counted around the box); the
# 100 k map must draw some.
set -euo pipefail
bin=${1:?usage: bench_scale_smoke.sh BIN_DIR}
out=$(mktemp /tmp/bench_scale_smoke.XXXXXX.json)
trap 'rm -f "$out"' EXIT
"$bin/bench_scale" --sizes 0.05,0.1 --pois 1 --shards 1,2 --loss 10 --repeat 1 --benchmark_out="$out" > /dev/null
jq -e '
  (.records | length == 2)
  and all(.records[]; .elements > 0 and .bytes_per_element_compact <= 16.1 and .bytes_per_element_full == 28
      and .server_rss_mb > 0 and .snapshot_write_s > 0 and .snapshot_read_s > 0
      and .sync_s > 0 and .sync_mb_per_s > 0 and .sync_lossy_s > 0 and .replica_rebuild_s >= 0
      and .srp_960_views_s > 0 and .srp_blocks_drawn >= 0)
  and (.records[1].elements == 2 * .records[0].elements)
  and (.records[1].srp_blocks_drawn > 0)
  and (.multi_poi | length == 2)
  and all(.multi_poi[]; .views == 960 and (.shard_s | length) == .shards and .predicted_s <= .sum_shard_s + .merge_s + 1e-4)
  and (.machine | length > 0)' "$out" > /dev/null || { echo "bench_scale_smoke: bad JSON:"; cat "$out"; exit 1; }
echo "bench_scale_smoke: ok"
