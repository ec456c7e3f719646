"""Command line: python -m pendulum_core simulate [--duration 60] [--seeds 5] [--set key=value ...]"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .params import params_from_dict
from .reference import builtin_reference
from .simulation import pd_reference, simulate
from .sway import MODEL_T_SKIP_S, sway_measures


def _overrides(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"error: --set takes key=value, got '{pair}'")
        out[key] = json.loads(value) if value not in ("", None) else value
    return out


def cmd_simulate(args: argparse.Namespace) -> int:
    try:
        p = params_from_dict(_overrides(args.set))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    pd = pd_reference(p)
    print(f"PD reference controller kp = {pd.kp:.1f} N m/rad, kd = {pd.kd:.1f} N m s/rad; "
          f"noise c = {p.noise_amplitude:.3f} N m, filter lambda = {p.filter_factor}")
    print(f"{args.seeds} runs of {args.duration:g} s, first {args.t_skip:g} s discarded, "
          f"COP {'low-passed at 10 Hz' if not args.raw else 'raw'}\n")
    rows = []
    for seed in range(args.seeds):
        tr = simulate(p, policy=pd, duration=args.duration, seed=seed)
        if tr.terminated:
            print(f"seed {seed}: fell at t = {tr.duration:.2f} s")
            continue
        cop = sway_measures(tr.cop * 1e3, tr.fs, t_skip_s=args.t_skip, lowpass_hz=None if args.raw else 10.0)
        com = sway_measures(tr.com * 1e3, tr.fs, t_skip_s=args.t_skip, lowpass_hz=None)
        rows.append((cop.time.rms_mm, cop.time.mean_velocity_mm_s, cop.spectral.f50_hz, cop.spectral.f95_hz,
                     com.time.rms_mm, com.spectral.f50_hz))
    header = ("COP RMS mm", "COP vel mm/s", "COP F50 Hz", "COP F95 Hz", "COM RMS mm", "COM F50 Hz")
    print("  ".join(f"{h:>12s}" for h in header))
    for r in rows:
        print("  ".join(f"{v:12.3f}" for v in r))
    if rows:
        print("  ".join(f"{v:12.3f}" for v in np.mean(rows, axis=0)) + "   (mean)")
    ref = builtin_reference()
    r = ref.ranges
    print(f"\n{ref.group[0].upper() + ref.group[1:]}, p5-p95 (Santos & Duarte 2016, built-in table): "
          f"COP AP RMS {r['ap_rms_mm'].p5:.1f}-{r['ap_rms_mm'].p95:.1f} mm, resultant speed "
          f"{r['resultant_velocity_mm_s'].p5:.1f}-{r['resultant_velocity_mm_s'].p95:.1f} mm/s, "
          f"AP F50 {r['ap_f50_hz'].p5:.2f}-{r['ap_f50_hz'].p95:.2f} Hz.")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core", description="Stance model tools")
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="closed-loop runs of the PD reference controller, with sway figures")
    s.add_argument("--duration", type=float, default=60.0, help="seconds per run (default 60)")
    s.add_argument("--seeds", type=int, default=5, help="number of runs, seeds 0..n-1 (default 5)")
    s.add_argument("--t-skip", type=float, default=MODEL_T_SKIP_S,
                   help=f"initial transient to discard, s (default {MODEL_T_SKIP_S:g})")
    s.add_argument("--raw", action="store_true", help="measure COP without the 10 Hz low-pass")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a model parameter")
    s.set_defaults(func=cmd_simulate)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
