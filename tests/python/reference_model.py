"""A slow, obvious numpy re-implementation of shared/spec/model.md, the reference that
the C++ fast path is checked against."""

import numpy as np


def rk4_rollout(p, theta0, omega0, actions, xi):
    """Step the spec's equations in plain numpy; returns dict of per-step arrays."""
    m, l, g, b, k = p.mass, p.length, p.gravity, p.damping, p.stiffness
    inertia = p.inertia if p.inertia > 0 else m * l * l
    lam, c, dt = p.filter_factor, p.noise_amplitude, p.dt

    def f(th, om, tau):
        return om, (tau + m * g * l * np.sin(th) - b * om - k * th) / inertia

    n = len(actions)
    out = {key: np.empty(n) for key in ("theta", "omega", "tau_nc", "tau", "cop", "com", "reward")}
    th, om, tau_prev = theta0, omega0, 0.0
    for i in range(n):
        a = np.clip(actions[i], -1.0, 1.0)
        tau_nc = p.tau_max * a
        tau = lam * (tau_nc + c * xi[i]) + (1 - lam) * tau_prev
        out["theta"][i], out["omega"][i] = th, om
        out["tau_nc"][i], out["tau"][i] = tau_nc, tau
        out["cop"][i] = -(tau - b * om - k * th) / (m * g)
        out["com"][i] = l * np.sin(th)
        out["reward"][i] = -(p.w_theta * th**2 + p.w_omega * om**2 + p.w_tau * a**2)
        k1 = f(th, om, tau)
        k2 = f(th + dt / 2 * k1[0], om + dt / 2 * k1[1], tau)
        k3 = f(th + dt / 2 * k2[0], om + dt / 2 * k2[1], tau)
        k4 = f(th + dt * k3[0], om + dt * k3[1], tau)
        th = th + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        om = om + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        tau_prev = tau
    return out
