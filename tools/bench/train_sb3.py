#!/usr/bin/env python3
"""Train Stable-Baselines3 TD3 (or DDPG) on the C++ stance environment through Gymnasium,
then evaluate it against the PD reference under the same noise.
Needs the optional extra: pip install -e '.[sb3]'.

Usage: python tools/train_sb3.py [--algo td3|ddpg] [--steps 50000] [--seed 0] [--out runs/sb3]"""

import argparse
import pathlib

import gymnasium
import numpy as np

import pendulum_core as pc
from pendulum_core.experiments import protocol
from pendulum_core.model.gym_env import ENV_ID


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", choices=("td3", "ddpg"), default="td3")
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/sb3")
    args = ap.parse_args()
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise

    env = gymnasium.make(ENV_ID)  # any model parameter can be passed here: gymnasium.make(ENV_ID, filter_factor=0.35)
    algo = {"td3": sb3.TD3, "ddpg": sb3.DDPG}[args.algo]
    model = algo("MlpPolicy", env, learning_starts=1000, policy_kwargs=dict(net_arch=[64, 64]),
                 action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)), seed=args.seed, verbose=1)
    model.learn(total_timesteps=args.steps, progress_bar=False)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / f"{args.algo}_seed{args.seed}")

    # Export the SB3 actor to the core's MLP, then evaluate it in C++ like our own policies.
    layers, modules = [], [m for m in model.actor.mu if hasattr(m, "weight")]
    for i, m in enumerate(modules):
        act = "tanh" if i == len(modules) - 1 else "relu"
        layers.append(dict(weight=m.weight.detach().double().numpy(), bias=m.bias.detach().double().numpy(),
                           activation=act))
    actor = pc.Mlp(layers)
    e = protocol.evaluate(pc.Params(), actor)
    print(f"{args.algo} seed {args.seed}: survived {e.survived.sum()}/{e.protocol.runs}, cost {e.cost_vs_reference:.2f}x PD, "
          f"raw COP F50 {e.cop_f50_full_band_hz:.1f} Hz")


if __name__ == "__main__":
    main()
