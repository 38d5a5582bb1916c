#!/usr/bin/env bash
# `make side-by-side`: training runs that share the cores. Times `taxel train td3bc` (2,000
# steps, 256-256 networks, no FQE) on a Pendulum dataset alone, several one after another and
# several at once: with taxel's settings (the threads follow the cores other processes leave
# free, OpenMP's default brief spin), with every core fixed and OpenMP's default waiting (what
# runs did before; OMP_WAIT_POLICY set to a value libgomp ignores), with every core fixed and
# passive waiting (what taxel sets where the threads are fixed above one), with one thread each,
# and the same seeds in one process (`--seeds`: their own runs side by side, one thread each, and
# TD3+BC's networks stacked along a seed dimension). Prints one row per case and the ratio of its
# time to "one after another".
# Arguments: STEPS (2000) and the counts of runs (2 4).
set -euo pipefail
cd "$(dirname -- "$0")/.."
scripts/setup.sh >/dev/null
cargo build --quiet --bins
taxel="${CARGO_TARGET_DIR:-target}/debug/taxel"
steps=${1:-2000}
counts=(${@:2})
[ ${#counts[@]} -gt 0 ] || counts=(2 4)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$taxel" --quiet collect --env pendulum --policy heuristic --noise 0.5 --steps 20000 --seed 0 \
  --out "$work/data"

# run NAME ENV... : one training run into a fresh folder, its stderr kept apart.
run() {
  local name=$1; shift
  env "$@" "$taxel" --quiet train td3bc --dataset "$work/data" --out "$work/runs/$name" \
    --steps "$steps" --fqe-steps 0 2>"$work/$name.err" || { cat "$work/$name.err" >&2; exit 1; }
}

# timed N MODE ENV... : N runs in a row (MODE seq) or at once (MODE par); prints the seconds.
timed() {
  local n=$1 mode=$2; shift 2
  rm -rf "$work/runs"
  local start end
  start=$(date +%s.%N)
  if [ "$mode" = seq ]; then
    for i in $(seq "$n"); do run "r$i" "$@"; done
  else
    for i in $(seq "$n"); do run "r$i" "$@" & done
    wait
  fi
  end=$(date +%s.%N)
  echo "$start $end" | awk '{ printf "%.1f", $2 - $1 }'
}

printf '[td3bc]\nstack_seeds = true\n' >"$work/stacked.toml"

# seeds_at_once N ARGS... : one run of N seeds (--seeds 0,...,N-1); prints the seconds.
seeds_at_once() {
  local n=$1; shift
  rm -rf "$work/runs"
  local start end
  start=$(date +%s.%N)
  "$taxel" --quiet train td3bc --dataset "$work/data" --out "$work/runs/seeds" --steps "$steps" \
    --fqe-steps 0 --seeds "$(seq -s, 0 $((n - 1)))" "$@"
  end=$(date +%s.%N)
  echo "$start $end" | awk '{ printf "%.1f", $2 - $1 }'
}

echo "taxel train td3bc --steps $steps --fqe-steps 0, $(nproc) cores ($(date -u +%F))"
printf '| %-48s | %8s | %s |\n' "case" "wall (s)" "vs one after another"
printf '|%s|%s|%s|\n' "$(printf -- '-%.0s' {1..50})" "----------" "----------------------"
alone=$(timed 1 seq)
cores=$(nproc)
spinning="every core, OpenMP's default waiting|OMP_NUM_THREADS=$cores OMP_WAIT_POLICY=default"
passive="every core, passive waiting|OMP_NUM_THREADS=$cores"
printf '| %-48s | %8s | %s |\n' "one run alone (taxel's settings)" "$alone" ""
for case in "$spinning" "$passive"; do
  printf '| %-48s | %8s | %s |\n' "one run alone, ${case%%|*}" "$(timed 1 seq ${case#*|})" ""
done
for n in "${counts[@]}"; do
  in_a_row=$(timed "$n" seq)
  printf '| %-48s | %8s | %s |\n' "$n in a row (taxel's settings)" "$in_a_row" "1.00"
  for case in "taxel's settings|" "$spinning" "$passive" "one thread each|OMP_NUM_THREADS=1"; do
    label=${case%%|*}
    settings=${case#*|}
    t=$(timed "$n" par $settings)
    ratio=$(echo "$t $in_a_row" | awk '{ printf "%.2f", $1 / $2 }')
    printf '| %-48s | %8s | %s |\n' "$n at once, $label" "$t" "$ratio"
  done
  for case in "side by side|" "stacked networks|--config $work/stacked.toml"; do
    t=$(seeds_at_once "$n" ${case#*|})
    ratio=$(echo "$t $in_a_row" | awk '{ printf "%.2f", $1 / $2 }')
    printf '| %-48s | %8s | %s |\n' "$n seeds in one run (--seeds), ${case%%|*}" "$t" "$ratio"
  done
done
