"""Writes the simulator logs the sim-ingest tests read, with the writers researchers use, and a
truth file decoded back by the same libraries.

    write_sim_variants.py OUT_DIR

OUT_DIR/minari/<id>/...   Minari datasets (Dict of Box and Tuple(Box, Discrete) observations,
                          Discrete actions, nested infos) in the hdf5 and arrow backends, written by
                          minari.create_dataset_from_buffers; truth from minari.load_dataset.
OUT_DIR/axis.npz          arrays with a leading episode axis and per-episode lengths (numpy.savez)
OUT_DIR/flat.npz          one run of steps with terminal/timeout flags (numpy.savez)
OUT_DIR/npy/episode_K/*.npy  one .npy file per episode and name (numpy.save)
OUT_DIR/truth.json        every array as decoded by minari / numpy
"""
import json
import os
import sys
import warnings

out = sys.argv[1]
os.environ["MINARI_DATASETS_PATH"] = os.path.join(out, "minari")
warnings.simplefilter("ignore")

import numpy as np  # noqa: E402
import minari  # noqa: E402
from gymnasium import spaces  # noqa: E402
from minari.data_collector import EpisodeBuffer  # noqa: E402

truth = {}
obs_space = spaces.Dict({
    "pos": spaces.Box(-1, 1, (2,), np.float32),
    "touch": spaces.Tuple((spaces.Box(0, 5, (3,), np.float64), spaces.Discrete(4))),
})
act_space = spaces.Discrete(3)
rng = np.random.default_rng(7)
buffers = []
for e, n in enumerate([4, 6, 3]):
    obs = {"pos": rng.random((n + 1, 2)).astype(np.float32), "touch": (rng.random((n + 1, 3)) * 5, rng.integers(0, 4, n + 1))}
    buffers.append(EpisodeBuffer(
        id=e, observations=obs, actions=rng.integers(0, 3, n), rewards=rng.normal(size=n),
        terminations=np.array([False] * (n - 1) + [e == 0]), truncations=np.array([False] * (n - 1) + [e != 0]),
        # 2-D infos: Minari 0.5.4 cannot read back 1-D infos from its Arrow backend.
        infos={"clock": np.arange(n + 1.0).reshape(-1, 1) * 0.05, "contact": {"force": rng.random((n + 1, 2, 2))}},
    ))
for fmt in ["hdf5", "arrow"]:
    ds = minari.create_dataset_from_buffers(
        dataset_id=f"test/dict-{fmt}-v0", buffer=buffers, observation_space=obs_space, action_space=act_space,
        algorithm_name="random", data_format=fmt, author="taxel tests", description="Dict and Tuple spaces")
    eps = []
    for ep, buf in zip(minari.load_dataset(f"test/dict-{fmt}-v0").iterate_episodes(), buffers):
        eps.append({
            "observation.pos": ep.observations["pos"].tolist(),
            "observation.touch.0": ep.observations["touch"][0].tolist(),
            "observation.touch.1": ep.observations["touch"][1].tolist(),
            "action": ep.actions.tolist(),
            "next.reward": ep.rewards.tolist(),
            "next.done": ep.terminations.tolist(),
            "next.truncated": ep.truncations.tolist(),
            "info.clock": ep.infos["clock"].tolist(),
            # Minari 0.5.4 decodes nested infos of its Arrow backend as an array of dicts: the
            # written array is the truth here.
            "info.contact.force": buf.infos["contact"]["force"].tolist(),
        })
    truth[f"dict-{fmt}"] = eps

# A leading episode axis, padded to 5 steps, with the true lengths.
lengths = np.array([5, 3])
obs = rng.normal(size=(2, 6, 4))
act = rng.normal(size=(2, 5, 2)).astype(np.float32)
rew = rng.normal(size=(2, 5))
np.savez(os.path.join(out, "axis.npz"), obs=obs, act=act, rew=rew, lengths=lengths)
loaded = np.load(os.path.join(out, "axis.npz"))
truth["axis"] = [{"observation.state": loaded["obs"][e, : n + 1].tolist(), "action": loaded["act"][e, :n].tolist(),
                  "next.reward": loaded["rew"][e, :n].tolist()} for e, n in enumerate(loaded["lengths"])]

# One run of 9 steps: terminal after step 2, timeout after step 6, two trailing steps.
states = rng.normal(size=(9, 3))
np.savez(os.path.join(out, "flat.npz"), observations=states, actions=rng.integers(0, 4, 9), rewards=rng.normal(size=9),
         terminals=np.array([0, 0, 1, 0, 0, 0, 0, 0, 0], np.uint8), timeouts=np.array([0, 0, 0, 0, 0, 0, 1, 0, 0], bool))
loaded = np.load(os.path.join(out, "flat.npz"))
truth["flat"] = {k: loaded[k].tolist() for k in loaded.files}

# One .npy per episode and name.
truth["npy"] = []
for e, n in enumerate([3, 2]):
    d = os.path.join(out, "npy", f"episode_{e}")
    os.makedirs(d)
    arrays = {"qpos": rng.normal(size=(n, 2)), "ctrl": rng.normal(size=(n, 1)).astype(np.float32), "reward": rng.normal(size=n)}
    for k, v in arrays.items():
        np.save(os.path.join(d, f"{k}.npy"), v)
    truth["npy"].append({k: np.load(os.path.join(d, f"{k}.npy")).tolist() for k in arrays})

with open(os.path.join(out, "truth.json"), "w") as f:
    json.dump(truth, f)
