"""Where sweeps and fits run: Ray, on this machine's cores by default, or on a cluster.

Ray does the scheduling, the retries of tasks whose worker died and the spreading over
machines; this module only starts it the same way for every command. Ray is the optional
extra `sweep` (pip install -e '.[sweep]'), which tools/setup.sh installs. On a cluster,
every node needs pendulum_core (and, for training, build/train) at the same path."""

from __future__ import annotations

import os
import sys


def require_ray():
    """The ray module, or a one-line error that says how to install it."""
    try:
        import ray
    except ImportError:
        raise SystemExit("error: Ray is not installed; run tools/setup.sh or pip install -e '.[sweep]'") from None
    return ray


def start(address: str | None = None, num_cpus: int | None = None):
    """Connect to the cluster at `address` ("auto", "ray://host:10001", "host:6379"), or start a
    local Ray with `num_cpus` workers (default: every core). Returns the ray module."""
    ray = require_ray()
    if ray.is_initialized():
        return ray
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    kwargs = dict(include_dashboard=False, logging_level="ERROR", log_to_driver=True)
    if address:
        ray.init(address=address, **kwargs)
    else:
        if num_cpus is not None and num_cpus < 1:
            raise SystemExit(f"error: --workers must be >= 1, got {num_cpus}")
        ray.init(num_cpus=num_cpus or os.cpu_count() or 1, **kwargs)
    return ray


def describe(ray) -> str:
    """One line: where the work runs."""
    resources = ray.cluster_resources()
    nodes = len([n for n in ray.nodes() if n.get("Alive")])
    return f"Ray: {nodes} node(s), {int(resources.get('CPU', 0))} CPU(s)"


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
