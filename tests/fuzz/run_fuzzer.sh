#!/usr/bin/env bash
# Runs one libFuzzer target for a bounded time on a copy of its seeds; fails on any finding and
# keeps the input that caused it in FINDINGS_DIR.
# usage: run_fuzzer.sh FUZZER SEEDS_DIR SECONDS FINDINGS_DIR
set -euo pipefail
fuzzer=$1 seeds=$2 seconds=$3 findings=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/corpus" "$findings"
[ -d "$seeds" ] && cp -r "$seeds"/. "$work/corpus/"
# A target may write seeds of its own (the map reader's: valid .cmap files) when asked.
COMBMAP_FUZZ_WRITE_SEEDS="$work/corpus" "$fuzzer" -runs=0 "$work/corpus" >/dev/null 2>&1 || true
set +e
# libFuzzer exits 77 on a finding by default, ctest's and the suite's code for a skipped test: 1 here.
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
  -error_exitcode=1 -timeout_exitcode=1 \
  -max_len=65536 -print_final_stats=1 -artifact_prefix="$work/" "$work/corpus" 2>&1 | tail -n 40
status=${PIPESTATUS[0]}
set -e
if [ "$status" -ne 0 ]; then
  for f in "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-*; do
    [ -e "$f" ] && cp "$f" "$findings/" && echo "finding kept: $findings/$(basename "$f")"
  done
  exit "$status"
fi
echo "$(basename "$fuzzer"): no finding in ${seconds} s"
