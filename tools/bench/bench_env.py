#!/usr/bin/env python3
"""Environment throughput from Python, side by side with a plain-Python implementation
of the same model (shared/spec/model.md), all driven by the PD reference controller.

Also the classical controller's closed-loop simulation on the delayed model, against the same
loop in plain Python.

With --two-axes: the one-axis model against the two-axis one, side by side,
each case on both: BatchEnvironment steps and 60 s simulate runs of the classical controller,
on the thesis model and on the fitted young adult (young_adult / young_adult_2d).

Usage: python tools/bench_env.py [--seconds 2] [--num-envs 1024] [--json out.json] [--two-axes]"""

from __future__ import annotations

import argparse
import collections
import json
import math
import platform
import random
import time

import numpy as np

import pendulum_core as pc
from pendulum_core.experiments.configs import resolve
from pendulum_core.experiments.runs import reference_controller


class PurePythonStance:
    """The spec's environment in plain Python: what a user would write without the core."""

    def __init__(self, p: pc.Params, seed: int = 0):
        self.p = p
        self.rng = random.Random(seed)
        self.inertia = p.effective_inertia
        self.theta = self.omega = self.tau = 0.0
        self.steps = 0

    def reset(self):
        p = self.p
        self.theta = self.rng.uniform(-p.theta0_max, p.theta0_max)
        self.omega = self.rng.uniform(-p.omega0_max, p.omega0_max)
        self.tau, self.steps = 0.0, 0
        return (self.theta, self.omega)

    def _acc(self, th, om, tau):
        p = self.p
        return (tau + p.mass * p.gravity * p.length * math.sin(th) - p.damping * om - p.stiffness * th) / self.inertia

    def step(self, action):
        p = self.p
        a = max(-1.0, min(1.0, action))
        th, om = self.theta, self.omega
        reward = -(p.w_theta * th * th + p.w_omega * om * om + p.w_tau * a * a)
        tau_nc = p.tau_max * a
        tau = p.filter_factor * (tau_nc + p.noise_amplitude * self.rng.gauss(0.0, 1.0)) + (1 - p.filter_factor) * self.tau
        cop = -(tau - p.damping * om - p.stiffness * th) / (p.mass * p.gravity)
        dt, h = p.dt, 0.5 * p.dt
        k1t, k1w = om, self._acc(th, om, tau)
        k2t, k2w = om + h * k1w, self._acc(th + h * k1t, om + h * k1w, tau)
        k3t, k3w = om + h * k2w, self._acc(th + h * k2t, om + h * k2w, tau)
        k4t, k4w = om + dt * k3w, self._acc(th + dt * k3t, om + dt * k3w, tau)
        self.theta = th + dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
        self.omega = om + dt / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        self.tau = tau
        self.steps += 1
        terminated = abs(self.theta) > p.theta_max
        truncated = self.steps >= p.max_steps
        return (self.theta, self.omega), reward, terminated, truncated, {"cop": cop}


def pure_python_delayed_pid(p: pc.Params, kp: float, kd: float, ki: float, n: int, seed: int = 0) -> list[float]:
    """The classical controller on the delayed model (spec "Sensory feedback and slow
    disturbance") in plain Python: what a fit would run without the core. The same equations,
    not the core's random stream (Python's own generator, every term drawn). Returns the COP."""
    rng = random.Random(seed)
    env = PurePythonStance(p, seed)
    lam = 1 - math.exp(-p.dt / p.muscle_time_constant) if p.muscle_time_constant > 0 else p.filter_factor
    r = math.exp(-p.dt / p.slow_time_constant)
    gain = p.slow_disturbance * math.sqrt(1 - r * r)
    d = p.delay_steps
    th, om = env.reset()
    seen = collections.deque([(th, om)] * d)
    z, tau_prev, integral, cop = p.slow_disturbance * rng.gauss(0, 1), 0.0, 0.0, []
    m, g, l, b, k = p.mass, p.gravity, p.length, p.damping, p.stiffness
    for _ in range(n):
        y_th, y_om = seen[0] if d else (th, om)
        y_th += p.sensory_noise_theta * rng.gauss(0, 1)
        y_om += p.sensory_noise_omega * rng.gauss(0, 1)
        integral += y_th * p.dt
        a = max(-1.0, min(1.0, (-kp * y_th - kd * y_om - ki * integral) / p.tau_max))
        z = r * z + gain * rng.gauss(0, 1)
        tau = lam * (p.tau_max * a + p.noise_amplitude * rng.gauss(0, 1) + z) + (1 - lam) * tau_prev
        cop.append(-(tau - b * om - k * th) / (m * g))
        if d:
            seen.popleft()
            seen.append((th, om))
        dt, h = p.dt, 0.5 * p.dt
        k1t, k1w = om, env._acc(th, om, tau)
        k2t, k2w = om + h * k1w, env._acc(th + h * k1t, om + h * k1w, tau)
        k3t, k3w = om + h * k2w, env._acc(th + h * k2t, om + h * k2w, tau)
        k4t, k4w = om + dt * k3w, env._acc(th + dt * k3t, om + dt * k3w, tau)
        th, om = th + dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t), om + dt / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        tau_prev = tau
    return cop


def rate(fn, seconds: float) -> float:
    """Steps per second of fn(), which runs a chunk and returns its step count; best of 3."""
    best = 0.0
    for _ in range(3):
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 3:
            steps += fn()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="time per case, s")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("--two-axes", action="store_true", help="one axis against two, side by side")
    args = ap.parse_args()
    if args.two_axes:
        return two_axes(args)

    p = pc.make_params(max_steps=10**9)
    pd = pc.pd_reference(p)
    kp, kd, tmax = pd.kp / p.tau_max, pd.kd / p.tau_max, p.tau_max

    def pd_steps(step, obs):
        """1000 steps of the PD reference through `step`, one Python call each."""
        def run():
            nonlocal obs
            for _ in range(1000):
                obs = step(-kp * obs[0] - kd * obs[1])[0]
            return 1000
        return run

    py_env = PurePythonStance(p)
    pure_python = pd_steps(py_env.step, py_env.reset())
    core_env = pc.Environment(p, seed=0)
    core_single = pd_steps(core_env.step, core_env.observation())

    batch = pc.BatchEnvironment(p, num_envs=args.num_envs, seed=0)
    bobs = batch.observation()

    def core_batched():
        nonlocal bobs
        for _ in range(20):
            bobs = batch.step(-kp * bobs[:, 0] - kd * bobs[:, 1])[0]
        return 20 * args.num_envs

    def core_simulate():  # 60 s runs, the length the sway analysis uses
        n = 6000
        for seed in range(20):
            pc.simulate(p, policy=pd, n_steps=n, seed=seed, stop_on_fall=False)
        return 20 * n

    # The classical controller on the delayed model (configs/presets/delayed.json, with sensory
    # noise): what the fits of the next issue call again and again.
    q = pc.make_params(preset="delayed", sensory_noise_theta=2e-4, sensory_noise_omega=1e-3, max_steps=10**9)
    pid = pc.ClassicalController.relative(q, 1.2, 0.35, 0.05)

    def pure_python_pid():
        pure_python_delayed_pid(q, pid.kp, pid.kd, pid.ki, 1000)
        return 1000

    def core_simulate_pid():
        for seed in range(20):
            pc.simulate(q, policy=pid, n_steps=6000, seed=seed, stop_on_fall=False)
        return 20 * 6000

    pid_results = {
        "pure_python_delayed_pid": rate(pure_python_pid, args.seconds),
        "core_simulate_delayed_pid_60s": rate(core_simulate_pid, args.seconds),
    }
    results = {
        "pure_python_env": rate(pure_python, args.seconds),
        "core_env_from_python": rate(core_single, args.seconds),
        f"core_batched_{args.num_envs}": rate(core_batched, args.seconds),
        "core_simulate_60s_runs": rate(core_simulate, args.seconds),
    }
    base = results["pure_python_env"]
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, 1 thread")
    print(f"{'case':32s} {'steps/s':>14s} {'vs pure Python':>15s}")
    for name, r in results.items():
        print(f"{name:32s} {r:14,.0f} {r / base:14.1f}x")
    print("classical controller (PID), 150 ms delay, sensory noise, slow disturbance:")
    for name, r in pid_results.items():
        print(f"{name:32s} {r:14,.0f} {r / pid_results['pure_python_delayed_pid']:14.1f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({**results, **pid_results}, f, indent=2)


def two_axes(args) -> None:
    """Steps per second of the one-axis and the two-axis model, case by case, in one run."""
    cases = {"thesis": ({}, {"ml_axis": True}), "young_adult": ({"preset": "young_adult"}, {"preset": "young_adult_2d"})}
    results = {}
    for name, (one, two) in cases.items():
        for axes, values in (("1-D", one), ("2-D", two)):
            p = pc.make_params(**values, max_steps=10**9)
            ctl = reference_controller(resolve({"env": values}), p)  # the preset's fitted gains, else the PD's
            batch = pc.BatchEnvironment(p, num_envs=args.num_envs, seed=0)
            zeros = np.zeros((args.num_envs, p.action_dim)) if p.ml_axis else np.zeros(args.num_envs)

            def batched(batch=batch, zeros=zeros):
                for _ in range(20):
                    batch.step(zeros)
                return 20 * args.num_envs

            def simulated(p=p, ctl=ctl):
                for seed in range(20):
                    pc.simulate(p, policy=ctl, n_steps=6000, seed=seed, stop_on_fall=False)
                return 20 * 6000

            results[f"{name} {axes} batched_{args.num_envs}"] = rate(batched, args.seconds)
            results[f"{name} {axes} simulate_classical_60s"] = rate(simulated, args.seconds)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, 1 thread")
    print(f"{'case':44s} {'1-D steps/s':>14s} {'2-D steps/s':>14s} {'2-D / 1-D':>10s}")
    for key in [k for k in results if " 1-D " in k]:
        one, two = results[key], results[key.replace(" 1-D ", " 2-D ")]
        print(f"{key.replace(' 1-D', ''):44s} {one:14,.0f} {two:14,.0f} {two / one:10.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
