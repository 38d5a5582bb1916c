#!/usr/bin/env bash
# `make fuzz`: every fuzz target (fuzz/fuzz_targets/) under libFuzzer for FUZZ_SECONDS each
# (default 180), memory capped, time per input capped. The committed seeds are fuzz/corpus/TARGET/;
# what libFuzzer finds that covers more goes to fuzz/found/TARGET/ (not committed); a crash, hang
# or over-allocation is written to fuzz/artifacts/TARGET/ and becomes a file in
# fuzz/regressions/TARGET/ with its fix (tests/corpora.rs replays them).
#   FUZZ_TARGETS="mcap db3" FUZZ_SECONDS=3600 make fuzz
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
command -v cargo-fuzz >/dev/null || cargo install --locked cargo-fuzz
seconds=${FUZZ_SECONDS:-180}
targets=${FUZZ_TARGETS:-mcap rosbag1 db3 msgdef decode npz mcap_roundtrip}
# Each input is ingested into a temporary folder: in memory where the machine has /dev/shm.
[[ -d /dev/shm && -z ${TMPDIR:-} ]] && export TMPDIR=/dev/shm
found=()
for t in $targets; do
  mkdir -p "fuzz/found/$t" "fuzz/artifacts/$t"
  echo "fuzz: $t for ${seconds}s"
  # A finding ends that target's run; the others still run. Leak detection is off: a leak is no
  # memory error in Rust, and LeakSanitizer's scan after each input halved the executions.
  cargo +nightly fuzz run --fuzz-dir fuzz --features libfuzzer "$t" "fuzz/found/$t" "fuzz/corpus/$t" -- \
    -max_total_time="$seconds" -rss_limit_mb=1024 -malloc_limit_mb=1024 -timeout=10 \
    -max_len=262144 -detect_leaks=0 -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$t/" || found+=("$t")
done
if ((${#found[@]})); then
  echo "fuzz: findings in ${found[*]}: see fuzz/artifacts/" >&2
  exit 1
fi
