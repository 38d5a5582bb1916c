#!/usr/bin/env bash
# `make compare`: taxel's offline learners beside d3rlpy 2.8.1 on the same data (see
# bench/compare_d3rlpy.py). Installs d3rlpy into .compare/ (once; safe to run again), builds taxel
# (the dev profile `make demo` uses; PROFILE=release for the release build) and prints the table.
# Arguments go to the Python script (--steps N, --pairs dqn,iql, --episodes E, --threads T).
set -euo pipefail
cd "$(dirname -- "$0")/.."
scripts/setup.sh
if ! PYTHONPATH=.compare/site:.compare/torch:.libtorch PYTHONNOUSERSITE=1 python3 -c 'import d3rlpy, torch, gymnasium, pyarrow' 2>/dev/null; then
  echo "compare: installing d3rlpy and what Python's torch needs into .compare/"
  rm -rf .compare.partial
  pip=(python3 -m pip install --quiet --disable-pip-version-check --no-warn-conflicts --no-compile)
  "${pip[@]}" --target .compare.partial/site -r bench/requirements-d3rlpy.txt
  "${pip[@]}" --no-deps --target .compare.partial/site d3rlpy==2.8.1
  "${pip[@]}" --target .compare.partial/torch -r bench/requirements-torch-python.txt
  rm -rf .compare
  mv .compare.partial .compare
fi
profile=${PROFILE:-dev}
cargo build --quiet --profile "$profile" --bin taxel
dir=$([ "$profile" = dev ] && echo debug || echo "$profile")
PYTHONPATH=.compare/site:.compare/torch:.libtorch PYTHONNOUSERSITE=1 PYTHONWARNINGS=ignore \
  exec python3 bench/compare_d3rlpy.py --taxel "${CARGO_TARGET_DIR:-target}/$dir/taxel" "$@"
