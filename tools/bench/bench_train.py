#!/usr/bin/env python3
"""Gradient-updated environment steps per second on one core: ./build/train against
Stable-Baselines3 DDPG, identical settings (64x64 networks, batch 256, one update per
env step, learning_starts 1000), the same environment through the Python bindings,
side by side in one run; beside them the trainer's default agent and the shipped default config
(configs/default.json as it is: its recipe and model). Needs the sb3 extra: pip install -e '.[sb3]'.

With --two-axes (no SB3 needed): the trainer on the one-axis model against the two-axis one
(env.ml_axis, two actions), side by side, for SB3's settings, the trainer's default agent, and
the shipped default configs (configs/default.json against the two-axis default_2d.json).

Usage: python tools/bench_train.py [--steps 6000] [--train build/train] [--json out.json] [--two-axes]"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import tempfile
import time

from pendulum_core import paths
from pendulum_core.experiments import trainer
LEARNING_STARTS = 1000


def flops_per_update(obs_dim=2, hidden=(64, 64), batch=256) -> float:
    """Multiply-adds x 2 of one DDPG update: critic on (s, a) and on target (s', a'),
    target actor, critic backward (2x forward), actor forward/backward through the critic."""
    def mlp(n_in):
        sizes = [n_in, *hidden, 1]
        return sum(a * b for a, b in zip(sizes, sizes[1:]))
    critic, actor = mlp(obs_dim + 1), mlp(obs_dim)
    fwd = 2 * batch
    # critic: target fwd + online fwd + online bwd (2x) + fwd/bwd in the actor loss (3x)
    # actor: target fwd + fwd + bwd (2x)
    return fwd * (critic * (1 + 1 + 2 + 3) + actor * (1 + 1 + 2))


def bench_ours(train: pathlib.Path, steps: int, agent: dict, tmp: pathlib.Path, name: str, env: dict | None = None) -> float:
    cfg = {
        "env": env or {},
        "agent": {"actor_hidden": [64, 64], "critic_hidden": [64, 64], "batch_size": 256, **agent},
        "train": {"total_steps": steps, "learning_starts": LEARNING_STARTS, "train_freq": 1, "gradient_steps": 1,
                  "eval_every": LEARNING_STARTS, "eval_episodes": 1, "eval_seconds": 10.0, "checkpoint_every": 0,
                  "threads": 1},
        "output": {"progress": False},
    }
    run_dir = tmp / name
    trainer.train(cfg, run_dir, train=train, overwrite=True, floor=False)
    return updated_rate(run_dir)


def updated_rate(run_dir: pathlib.Path) -> float:
    """Updated env steps per second from the trainer's timing.jsonl, after the random phase."""
    timing = [json.loads(line) for line in (run_dir / "timing.jsonl").read_text().splitlines()]
    first = next(t for t in timing if t["step"] == LEARNING_STARTS)
    return (timing[-1]["step"] - first["step"]) / (timing[-1]["wall_s"] - first["wall_s"])


def bench_sb3(steps: int) -> tuple[float, float]:
    import gymnasium
    import numpy as np
    import torch
    from stable_baselines3 import DDPG
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    import pendulum_core  # noqa: F401  (registers the environment)

    torch.set_num_threads(1)

    class Clock(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == LEARNING_STARTS:
                self.t0 = time.perf_counter()
            return True

    env = gymnasium.make("pendulum_core/InvertedPendulumSway-v0")
    model = DDPG("MlpPolicy", env, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=LEARNING_STARTS,
                 batch_size=256, train_freq=1, gradient_steps=1, policy_kwargs=dict(net_arch=[64, 64]),
                 action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)), seed=0, device="cpu", verbose=0)
    clock = Clock()
    model.learn(total_timesteps=steps, callback=clock)
    rate = (steps - LEARNING_STARTS) / (time.perf_counter() - clock.t0)
    # The arithmetic ceiling on this core: a sustained float32 GEMM of mini-batch shape.
    a, b = torch.randn(256, 64), torch.randn(64, 64)
    for _ in range(100):
        a @ b
    t0, n = time.perf_counter(), 20000
    for _ in range(n):
        a @ b
    gflops = 2 * 256 * 64 * 64 * n / (time.perf_counter() - t0) / 1e9
    return rate, gflops


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=6000, help="env steps per run, including 1000 random ones")
    ap.add_argument("--train", help="build/train (default: the repository's)")
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("--two-axes", action="store_true", help="the one-axis model against the two-axis one")
    args = ap.parse_args()
    if args.two_axes:
        return two_axes(args)
    train = pathlib.Path(args.train) if args.train else None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        sb3, gflops = bench_sb3(args.steps)
        # SB3's DDPG as it is: plain actor, no smoothing terms, one-step returns, constant rates.
        plain = bench_ours(train, args.steps,
                           {"algorithm": "ddpg", "odd_actor": False, "smooth_temporal": 0.0, "smooth_spatial": 0.0,
                            "n_step": 1, "lr_schedule": "constant", "exploration": "gaussian",
                            "exploration_sigma": 0.1}, tmp, "plain")
        default = bench_ours(train, args.steps, {}, tmp, "default")
        shipped = bench_config(train, args.steps, paths.CONFIGS / "default.json", tmp, "default_config")
    ceiling = gflops * 1e9 / flops_per_update()
    rows = {
        "sb3_ddpg": sb3,
        "ours_ddpg_same_settings": plain,
        "ours_default_agent_odd_caps_nstep5": default,
        "ours_default_config": shipped,
    }
    print(f"machine: {platform.machine()}, 1 thread; {args.steps - LEARNING_STARTS} updated steps per case")
    print(f"ceiling: {flops_per_update() / 1e6:.1f} MFLOP per update at {gflops:.1f} GFLOP/s "
          f"(torch sgemm 256x64x64) = {ceiling:,.0f} steps/s")
    print(f"{'case':36s} {'steps/s':>9s} {'vs SB3':>8s} {'of ceiling':>11s}")
    for name, r in rows.items():
        print(f"{name:36s} {r:9.0f} {r / sb3:7.1f}x {r / ceiling:10.0%}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({**rows, "gflops": gflops, "ceiling": ceiling}, indent=2))


def bench_config(train: pathlib.Path, steps: int, config: pathlib.Path, tmp: pathlib.Path, name: str) -> float:
    """A shipped config as it is (its recipe and preset), for `steps` steps of which the first
    LEARNING_STARTS are random, on one thread."""
    overrides = {"train.total_steps": steps, "train.learning_starts": LEARNING_STARTS,
                 "train.eval_every": LEARNING_STARTS, "train.eval_episodes": 1, "train.checkpoint_every": 0,
                 "train.threads": 1}
    run_dir = tmp / name
    trainer.train(config, run_dir, overrides=overrides, train=train, overwrite=True, floor=False)
    return updated_rate(run_dir)


def two_axes(args) -> None:
    plain = {"algorithm": "ddpg", "odd_actor": False, "smooth_temporal": 0.0, "smooth_spatial": 0.0, "n_step": 1,
             "lr_schedule": "constant", "exploration": "gaussian", "exploration_sigma": 0.1}
    rows = {}
    train = pathlib.Path(args.train) if args.train else None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for name, agent in (("sb3_settings", plain), ("default_agent", {})):
            for axes, env in (("1-D", {}), ("2-D", {"ml_axis": True})):
                rows[f"{name} {axes}"] = bench_ours(train, args.steps, agent, tmp, f"{name}_{axes}", env)
        for axes, config in (("1-D", paths.CONFIGS / "default.json"),
                             ("2-D", paths.study_config("two_axes", "default_2d.json"))):
            rows[f"default_config {axes}"] = bench_config(train, args.steps, config, tmp, f"config_{axes}")
    print(f"machine: {platform.machine()}, 1 thread; {args.steps - LEARNING_STARTS} updated steps per case")
    print(f"{'case':20s} {'1-D steps/s':>12s} {'2-D steps/s':>12s} {'2-D / 1-D':>10s}")
    for name in ("sb3_settings", "default_agent", "default_config"):
        one, two = rows[f"{name} 1-D"], rows[f"{name} 2-D"]
        print(f"{name:20s} {one:12.0f} {two:12.0f} {two / one:10.2f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
