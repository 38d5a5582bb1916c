"""taxel's offline learners beside d3rlpy's, on the same data, network sizes, batch, gradient steps
and threads, in one run. Run through bench/compare_d3rlpy.sh (`make compare`), which installs
d3rlpy and builds taxel first.

Both sides read the Parquet files that `taxel collect` writes once per environment (d3rlpy
through pyarrow) and train for the same number of gradient steps without any evaluation inside
the timed part (taxel with --fqe-steps 0, d3rlpy without evaluators); then both greedy policies
run in gymnasium's environment on the same reset seeds. taxel's policy is
rebuilt from policy.json + policy.safetensors with nothing but numpy, as the README's recipe does.
"""

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

# (taxel learner, d3rlpy learner, environment, dataset)
PAIRS = {
    "dqn": ("dqn", "DoubleDQN", "CartPole-v1", "cartpole"),
    "cql-dqn": ("cql", "DiscreteCQL", "CartPole-v1", "cartpole"),
    "sac": ("sac", "SAC", "Pendulum-v1", "pendulum"),
    "cql-sac": ("cql", "CQL", "Pendulum-v1", "pendulum"),
    "iql": ("iql", "IQL", "Pendulum-v1", "pendulum"),
    "td3bc": ("td3bc", "TD3PlusBC", "Pendulum-v1", "pendulum"),
}

# The behaviour data of the README's and the quality tests' examples.
COLLECT = {
    "cartpole": ["--env", "cartpole", "--epsilon", "0.4", "--steps", "20000", "--seed", "1"],
    "pendulum": ["--env", "pendulum", "--noise", "0.5", "--steps", "20000", "--seed", "1"],
}


def taxel(binary, *args):
    out = subprocess.run([binary, *args, "--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def read_dataset(path):
    """The frames of a taxel dataset as d3rlpy's MDPDataset wants them: per episode, every frame
    whose successor is used, the terminal frame flagged in `terminals`, and a truncated episode's
    last observation kept (flagged in `timeouts`) so that d3rlpy bootstraps from it."""
    files = sorted(Path(path, "data").glob("chunk-*/file-*.parquet"))
    t = pa.concat_tables([pq.read_table(f) for f in files])
    obs = np.asarray(t["observation.state"].to_pylist(), dtype=np.float32)
    action = np.asarray(t["action"].to_pylist())
    reward = np.asarray(t["next.reward"].to_pylist(), dtype=np.float32)
    done = np.asarray(t["next.done"].to_pylist(), dtype=bool)
    episode = np.asarray(t["episode_index"].to_pylist())
    keep, terminals, timeouts = [], [], []
    for e in np.unique(episode):
        rows = np.flatnonzero(episode == e)
        ends = np.flatnonzero(done[rows])
        if len(ends):
            # The frame after a terminal one is never a state to learn from.
            rows = rows[: ends[0] + 1]
            flags = ([0] * (len(rows) - 1) + [1], [0] * len(rows))
        else:
            flags = ([0] * len(rows), [0] * (len(rows) - 1) + [1])
        keep.extend(rows)
        terminals.extend(flags[0])
        timeouts.extend(flags[1])
    keep = np.asarray(keep)
    return obs[keep], action[keep], reward[keep], np.asarray(terminals, np.float32), np.asarray(timeouts, np.float32)


def safetensors(path):
    """The tensors of a .safetensors file, with numpy alone (8-byte header length, JSON header, data)."""
    raw = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    data = raw[8 + n :]
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        a, b = info["data_offsets"]
        assert info["dtype"] == "F32", info
        out[name] = np.frombuffer(data[a:b], dtype=np.float32).reshape(info["shape"])
    return out


class TaxelPolicy:
    """taxel's exported policy, rebuilt from its two files (the README's recipe, in numpy)."""

    def __init__(self, run):
        self.p = json.loads(Path(run, "policy.json").read_text())
        self.w = safetensors(Path(run, "policy.safetensors"))

    def layer(self, x, l):
        y = x @ self.w[l["weight"]].T + self.w[l["bias"]]
        return {"relu": lambda v: np.maximum(v, 0), "tanh": np.tanh}.get(l["activation"], lambda v: v)(y)

    def __call__(self, obs):
        o = self.p["observation"]
        x = (np.asarray(obs, np.float32) - np.asarray(o["mean"])) / np.asarray(o["std"])
        for l in self.p["network"]["trunk"]:
            x = self.layer(x, l)
        out, action = self.p["network"]["output"], self.p["action"]
        if out["type"] == "q":
            qs = [self.layer(x, h) for h in out["heads"]]
            if out.get("value"):
                v = self.layer(x, out["value"])
                qs = [v + q - q.mean() for q in qs]
            return int(np.argmax(qs[0]))
        a = np.tanh(self.layer(x, out["mean"]))
        lo, hi = np.asarray(action["low"]), np.asarray(action["high"])
        return lo + (a + 1) / 2 * (hi - lo)


def evaluate(env_name, act, episodes, seed):
    """Mean return and its standard error over `episodes` greedy episodes, reset seeds seed + i."""
    import gymnasium as gym

    env = gym.make(env_name)
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, over = 0.0, False
        while not over:
            obs, r, term, trunc, _ = env.step(act(obs))
            total += r
            over = term or trunc
        returns.append(total)
    r = np.asarray(returns)
    return r.mean(), r.std(ddof=1) / math.sqrt(len(r))


def d3rlpy_learner(name, continuous, low, high):
    import d3rlpy
    from d3rlpy.models.encoders import VectorEncoderFactory

    enc = VectorEncoderFactory(hidden_units=[256, 256])
    common = dict(batch_size=256, gamma=0.99, observation_scaler=d3rlpy.preprocessing.StandardObservationScaler())
    if continuous:
        common["action_scaler"] = d3rlpy.preprocessing.MinMaxActionScaler(minimum=low, maximum=high)
        nets = dict(actor_encoder_factory=enc, critic_encoder_factory=enc, actor_learning_rate=3e-4, critic_learning_rate=3e-4)
    if name == "DoubleDQN":
        return d3rlpy.algos.DoubleDQNConfig(encoder_factory=enc, learning_rate=3e-4, target_update_interval=1000, **common)
    if name == "DiscreteCQL":
        return d3rlpy.algos.DiscreteCQLConfig(encoder_factory=enc, learning_rate=3e-4, target_update_interval=1000, alpha=1.0, **common)
    if name == "SAC":
        return d3rlpy.algos.SACConfig(temp_learning_rate=3e-4, initial_temperature=1.0, tau=0.005, n_critics=2, **nets, **common)
    if name == "CQL":
        # taxel's CQL(H) weight is fixed at 5 (no Lagrangian tuning): the same here.
        return d3rlpy.algos.CQLConfig(temp_learning_rate=3e-4, initial_temperature=1.0, conservative_weight=5.0, alpha_learning_rate=0.0, n_action_samples=10, tau=0.005, **nets, **common)
    if name == "IQL":
        return d3rlpy.algos.IQLConfig(expectile=0.7, weight_temp=3.0, max_weight=100.0, tau=0.005, n_critics=2, value_encoder_factory=enc, **nets, **common)
    if name == "TD3PlusBC":
        return d3rlpy.algos.TD3PlusBCConfig(alpha=2.5, target_smoothing_sigma=0.2, target_smoothing_clip=0.5, update_actor_interval=2, tau=0.005, **nets, **common)
    raise ValueError(name)


def run_taxel(a, ours, pair, ds, steps, seed, env_name):
    """Trains taxel's learner; its gradient steps/s and its policy's mean return."""
    run = a.out / f"taxel-{pair}-{seed}"
    if run.exists():
        subprocess.run(["rm", "-rf", str(run)], check=True)
    cfg = a.out / "taxel.toml"
    # Every frame for training, as d3rlpy gets them; no checkpoints inside the timed loop.
    cfg.write_text("holdout = 0.0\nlog_every = 1000\ncheckpoint_every = 1000000\n")
    s = taxel(a.taxel, "train", ours, "--dataset", str(ds), "--out", str(run), "--steps", str(steps), "--seed", str(seed), "--fqe-steps", "0", "--config", str(cfg))
    return steps / s["training_seconds"], evaluate(env_name, TaxelPolicy(run), a.episodes, 0)


def d3rlpy_dataset(ds):
    """The dataset as d3rlpy's MDPDataset, with the action bounds of a continuous space."""
    import d3rlpy

    obs, action, reward, terminals, timeouts = read_dataset(ds)
    continuous = action.dtype.kind == "f"
    bounds = None
    if continuous:
        space = json.loads((ds / "meta" / "taxel.json").read_text())["action_space"]
        bounds = np.asarray(space["low"], np.float32), np.asarray(space["high"], np.float32)
        action = action.reshape(len(action), -1).astype(np.float32)
    kind = d3rlpy.ActionSpace.CONTINUOUS if continuous else d3rlpy.ActionSpace.DISCRETE
    return d3rlpy.dataset.MDPDataset(obs, action, reward, terminals, timeouts, action_space=kind), bounds


def run_d3rlpy(a, theirs, data, steps, seed, env_name):
    """Trains d3rlpy's learner on the same frames; its gradient steps/s and its policy's mean return."""
    import d3rlpy

    dataset, bounds = data
    continuous = bounds is not None
    low, high = bounds if continuous else (None, None)
    d3rlpy.seed(seed)
    learner = d3rlpy_learner(theirs, continuous, low, high).create(device="cpu:0")
    # Networks built and scalers fitted before the clock starts, as taxel's clock starts after
    # loading the dataset and building the learner.
    learner.build_with_dataset(dataset)
    t0 = time.perf_counter()
    learner.fit(dataset, n_steps=steps, n_steps_per_epoch=steps, show_progress=False, save_interval=10**9, logger_adapter=d3rlpy.logging.NoopAdapterFactory())
    rate = steps / (time.perf_counter() - t0)
    return rate, evaluate(env_name, lambda o: learner.predict(np.asarray(o, np.float32)[None])[0], a.episodes, 0)


def summary(results):
    """Mean steps/s, and the mean return with its spread: the standard deviation over seeds when
    there are several, else the standard error over the evaluation episodes."""
    rates = [r for r, _ in results]
    means = [ret[0] for _, ret in results]
    spread = float(np.std(means, ddof=1)) if len(means) > 1 else results[0][1][1]
    return float(np.mean(rates)), float(np.mean(means)), spread, means


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--taxel", required=True, help="the taxel binary")
    ap.add_argument("--out", default="runs/compare", type=Path)
    ap.add_argument("--pairs", default=",".join(PAIRS), help="which of " + ", ".join(PAIRS))
    ap.add_argument("--steps", type=int, default=10000, help="gradient steps of every learner")
    ap.add_argument("--steps-for", action="append", default=[], metavar="PAIR=N", help="another number of steps for one pair (both sides), e.g. cql-sac=3000")
    ap.add_argument("--seeds", type=int, default=1, help="training seeds 0..N-1 of each learner")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()

    import logging

    import structlog
    import torch

    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.ERROR))
    steps_for = {k: int(v) for k, v in (s.split("=") for s in a.steps_for)}
    torch.set_num_threads(a.threads)
    os.environ["OMP_NUM_THREADS"] = str(a.threads)
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for pair in a.pairs.split(","):
        ours, theirs, env_name, data = PAIRS[pair]
        steps = steps_for.get(pair, a.steps)
        ds = a.out / data
        if not ds.exists():
            taxel(a.taxel, "collect", *COLLECT[data], "--out", str(ds))
        mine, peer = [], []
        theirs_data = d3rlpy_dataset(ds)
        for seed in range(a.seeds):
            mine.append(run_taxel(a, ours, pair, ds, steps, seed, env_name))
            peer.append(run_d3rlpy(a, theirs, theirs_data, steps, seed, env_name))
            print(f"{pair} seed {seed}: taxel {mine[-1][0]:.0f} steps/s, return {mine[-1][1][0]:.1f}; d3rlpy {theirs} {peer[-1][0]:.0f} steps/s, return {peer[-1][1][0]:.1f}", flush=True)
        rows.append((pair, theirs, steps, summary(mine), summary(peer)))

    print()
    spread = "standard deviation over seeds" if a.seeds > 1 else "standard error over the episodes"
    print(f"batch 256, 256-256, {a.threads} threads, seeds 0–{a.seeds - 1}; returns over {a.episodes} gymnasium episodes (reset seeds 0–{a.episodes - 1}): mean ± {spread}")
    print("| pair | gradient steps | taxel steps/s | d3rlpy steps/s | ratio | taxel return | d3rlpy return |")
    print("|---|---|---|---|---|---|---|")
    for pair, theirs, steps, (tr, tm, ts, _), (dr, dm, dsd, _) in rows:
        print(f"| {pair} / {theirs} | {steps} | {tr:.0f} | {dr:.0f} | {tr / dr:.2f}× | {tm:.1f} ± {ts:.1f} | {dm:.1f} ± {dsd:.1f} |")


if __name__ == "__main__":
    sys.exit(main())
