#!/usr/bin/env python3
"""Steps per second through the Gymnasium API, single and vectorized, against a
plain-Python Gymnasium implementation of the same dynamics, side by side in one run.

Usage: python tools/bench_gym.py [--seconds 2] [--num-envs 1024]"""

from __future__ import annotations

import argparse
import pathlib
import sys

import gymnasium
import numpy as np
from gymnasium import spaces

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_env import PurePythonStance, rate  # noqa: E402  the same plain-Python model and timer

import pendulum_core as pc  # noqa: E402
from pendulum_core.model.gym_env import ENV_ID  # noqa: E402


class PurePythonGymEnv(gymnasium.Env):
    """What a user would write: the spec's model as a plain-Python Gymnasium env."""

    def __init__(self, **params):
        self.p = pc.make_params(**params)
        self.model = PurePythonStance(self.p)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.model.rng.seed(seed)
        return np.array(self.model.reset()), {}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.model.step(float(action[0]))
        return np.array(obs), reward, terminated, truncated, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--num-envs", type=int, default=1024)
    args = ap.parse_args()
    n = args.num_envs
    action = np.zeros(1, dtype=np.float32)

    def single(env):
        env.reset(seed=0)

        def run():
            for _ in range(1000):
                _, _, te, tr, _ = env.step(action)
                if te or tr:
                    env.reset()
            return 1000
        return run

    py_env = PurePythonGymEnv()
    ours = gymnasium.make(ENV_ID)  # with Gymnasium's default wrappers, as users get it
    ours_raw = ours.unwrapped
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    actions = np.zeros((n, 1), dtype=np.float32)

    def vec_run():
        for _ in range(20):
            vec.step(actions)
        return 20 * n

    batch = pc.BatchEnvironment(num_envs=n, seed=0)
    flat = np.zeros(n)

    def raw_run():
        for _ in range(20):
            batch.step(flat)
        return 20 * n

    sync = gymnasium.vector.SyncVectorEnv([lambda: PurePythonGymEnv() for _ in range(64)])
    sync.reset(seed=0)
    sync_actions = np.zeros((64, 1), dtype=np.float32)

    def sync_run():
        for _ in range(10):
            sync.step(sync_actions)
        return 640

    results = {
        "plain-Python gym env": rate(single(py_env), args.seconds),
        "ours, gymnasium.make (wrapped)": rate(single(ours), args.seconds),
        "ours, env.unwrapped": rate(single(ours_raw), args.seconds),
        "plain-Python envs in SyncVectorEnv (64)": rate(sync_run, args.seconds),
        f"ours, vector env ({n})": rate(vec_run, args.seconds),
        f"raw BatchEnvironment.step ({n})": rate(raw_run, args.seconds),
    }
    base = results["plain-Python gym env"]
    print(f"{'case':42s} {'steps/s':>12s} {'vs plain Python':>16s}")
    for name, r in results.items():
        print(f"{name:42s} {r:12,.0f} {r / base:15.1f}x")
    print(f"vector env / raw batched call: {results[f'ours, vector env ({n})'] / results[f'raw BatchEnvironment.step ({n})']:.2f}")


if __name__ == "__main__":
    main()
