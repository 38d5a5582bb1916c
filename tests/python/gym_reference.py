"""Steps gymnasium's own CartPole-v1 and Pendulum-v1 from given states with given actions, for
the test that checks taxel's built-in environments against them.

    gym_reference.py IN.json OUT.json

IN: {"cartpole": [{"state": [x, xd, th, thd], "actions": [0, 1, ...]}, ...],
     "pendulum": [{"state": [th, thd], "actions": [u, ...]}, ...]}
OUT: the same lists with "observations", "rewards", "terminated" per step, and each env's
max_episode_steps and spaces.
"""
import json
import sys
import warnings

import gymnasium as gym
import numpy as np

warnings.simplefilter("ignore")
spec = json.load(open(sys.argv[1]))
out = {}
for key, env_id in [("cartpole", "CartPole-v1"), ("pendulum", "Pendulum-v1")]:
    env = gym.make(env_id)
    runs = []
    for case in spec[key]:
        env.reset(seed=0)
        env.unwrapped.state = np.array(case["state"], dtype=np.float64)
        if key == "cartpole":
            env.unwrapped.steps_beyond_terminated = None
        obs, rews, terms = [], [], []
        for a in case["actions"]:
            action = int(a) if key == "cartpole" else np.array([a], dtype=np.float32)
            o, r, term, trunc, _ = env.step(action)
            obs.append([float(v) for v in o])
            rews.append(float(r))
            terms.append(bool(term))
            if term:
                break
        runs.append({"observations": obs, "rewards": rews, "terminated": terms})
    a = env.action_space
    out[key] = {
        "runs": runs,
        "max_episode_steps": env.spec.max_episode_steps,
        "action_space": {"n": int(a.n)} if hasattr(a, "n") else {"low": a.low.tolist(), "high": a.high.tolist()},
    }
json.dump(out, open(sys.argv[2], "w"))
