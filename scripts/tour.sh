#!/usr/bin/env bash
# A tour of the commands on bundled data (`make tour`): everything taxel does, on the recordings
# and the LeRobot dataset in tests/fixtures, an offline learner on collected CartPole data, and the
# affordance networks on the bundled explorations and a small test bed.
# Outputs go to demo-out/, made anew on each run.
set -euo pipefail
cd "$(dirname "$0")/.."
taxel=${1:-target/debug/taxel}
data=tests/fixtures/lerobot/tactile_push
out=demo-out
rm -rf "$out"
mkdir -p "$out"
step() { printf '\n== %s\n$ %s\n' "$1" "${*:2}"; "${@:2}"; }

recording=tests/fixtures/mcap/ros2_lz4.mcap
step "a bundled recording (ROS2 CDR in MCAP, written by mcap-ros2-support)" "$taxel" inspect "$recording"
step "every message decoded from the schemas in the file, one Parquet table per topic" \
  "$taxel" ingest "$recording" --out "$out/push-topics"
step "one row per control step: the push recording aligned at 10 Hz (examples/push_build.toml)" \
  "$taxel" build --spec examples/push_build.toml --out "$out/push" "$out/push-topics"
step "the same spec on the ROS1 bag of the same recording gives the same dataset" \
  "$taxel" build --spec examples/push_build.toml --out "$out/push-from-bag" tests/fixtures/ros1/push_lz4.bag
step "a MuJoCo hand log (numpy.savez) straight into a dataset" \
  "$taxel" ingest-sim tests/fixtures/sim/hand_episodes.npz --out "$out/hand" --task "push ball"
step "the same hand as a Minari dataset (N+1 observations: the final one kept)" \
  "$taxel" ingest-sim tests/fixtures/sim/minari/handsim/three-finger-push-v0 --out "$out/hand-minari"
step "seed 004's reward (eq. 3.1, curriculum 2) on the hand log's ball, as relabel applies it to any dataset" \
  "$taxel" ingest-sim tests/fixtures/sim/hand_episodes.npz --out "$out/hand-rewarded" --reward examples/hand_ball_reward.toml
step "what the bundled dataset (written by LeRobot) holds" "$taxel" info "$data"
step "per-object replay buffers, as if recorded separately" \
  "$taxel" filter "$data" --where "task LIKE 'push cuboid%'" --out "$out/cuboid"
"$taxel" filter "$data" --where "task LIKE 'push cylinder%'" --out "$out/cylinder"
step "focused training (seed 000, IV-A): one buffer from both object sets" \
  "$taxel" merge --tag cuboid="$out/cuboid" --tag cylinder="$out/cylinder" --out "$out/focused"
step "a 40/60 mix of the two (seed 001's retraining recipe)" \
  "$taxel" merge --tag cuboid="$out/cuboid" --tag cylinder="$out/cylinder" --mix cuboid=0.4,cylinder=0.6 --seed 1 --out "$out/mix"
step "returns per episode and source" \
  "$taxel" query "$out/focused" --sql 'SELECT episode_index, source, task, COUNT(*) AS frames, SUM("next.reward") AS return FROM frames GROUP BY episode_index, source, task ORDER BY episode_index'
step "folds that never split an object across train and test" \
  "$taxel" split "$out/focused" --folds 2 --group task --seed 0
step "statistics of the merged buffer (recomputed over the union)" \
  "$taxel" stats "$out/focused" --features observation.state,action,next.reward
step "tactile encodings of seeds 000, 003 and 004 added to the buffer" \
  "$taxel" features apply --pipeline examples/tactile_encodings.toml "$out/focused" --out "$out/focused-features"
step "seed 001's autoencoder on the 48 taxel values (48 -> 10 -> 5)" \
  "$taxel" features ae train --dataset "$out/focused" --input observation.tactile --out "$out/ae" --epochs 200 --seed 0
step "its goodness of fit and a picture of the latent space" \
  "$taxel" features ae report "$out/ae" "$out/focused" --png "$out/latent.png" --label task
step "a behaviour to learn from, without hardware (CartPole, PD on the pole angle, 40 % random)" \
  "$taxel" collect --env cartpole --policy heuristic --epsilon 0.4 --steps 20000 --seed 1 --out "$out/cartpole"
step "offline CQL-DQN from that dataset alone" \
  "$taxel" train cql --dataset "$out/cartpole" --out "$out/cartpole-cql" --config examples/cartpole_cql.toml --steps 4000
step "how the learned policy does in the environment" \
  "$taxel" eval "$out/cartpole-cql" --env cartpole --episodes 10 --seed 0
step "a lab's explorations, one folder per trial (examples/explorations), as an exploration dataset" \
  "$taxel" affordance import examples/explorations --out "$out/explorations"
step "seed 003's setting as a test bed: look-alike objects with hidden masses, outcomes from physics" \
  "$taxel" affordance synth --out "$out/synth" --objects 10 --seed 0
step "tAGN and DAP under five-fold cross-validation (seen protocol): AUROC mean ± SD" \
  "$taxel" affordance cv --dataset "$out/synth" --models tagn,dap --explorations 1,5 --folds 5 --out "$out/cv"
printf '\nDone: datasets in %s/ (LeRobot v3.0 layout; pyarrow, polars and DuckDB read them as they are).\n' "$out"
