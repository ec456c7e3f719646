"""A slow, obvious numpy re-implementation of shared/spec/model.md, the reference that
the C++ fast path is checked against: body, RK4, torque noise and filter (or muscle time
constant), slow disturbance, sensory delay and noise, efference copy."""

import numpy as np


def rk4_rollout(p, theta0, omega0, actions=None, xi=None, *, policy=None, n=None, z0=0.0, eta0=(0.0, 0.0)):
    """Step the spec's equations in plain numpy; returns a dict of per-step arrays and the
    observations seen. Either open-loop `actions` (n,) or a closed-loop `policy(obs, k)`.
    xi: the step draws, (n,) for the thesis's model or (n, noise_dim) in the spec's order
    xi, zeta, eta_1, eta_2 (a term with zero amplitude has no column). z0, eta0: the reset's
    draws of the disturbance (N m) and of the first observation's sensory noise."""
    m, l, g, b, k = p.mass, p.length, p.gravity, p.damping, p.stiffness
    inertia = p.inertia if p.inertia > 0 else m * l * l
    dt, c = p.dt, p.noise_amplitude
    lam = 1 - np.exp(-dt / p.muscle_time_constant) if p.muscle_time_constant > 0 else p.filter_factor
    d = int(np.floor(p.sensory_delay / dt + 0.5))  # std::lround: halves away from zero
    r = np.exp(-dt / p.slow_time_constant)
    slow_on, s_th, s_om = p.slow_disturbance > 0, p.sensory_noise_theta, p.sensory_noise_omega
    n = len(actions) if actions is not None else n
    draws = np.asarray(xi, dtype=float).reshape(n, -1)

    def f(th, om, tau):
        return om, (tau + m * g * l * np.sin(th) - b * om - k * th) / inertia

    out = {key: np.empty(n) for key in ("theta", "omega", "action", "tau_nc", "tau", "disturbance", "cop", "com",
                                        "reward")}
    seen = []
    th, om, tau_prev, z = theta0, omega0, 0.0, z0
    states, sent = [], []  # every pre-step (theta, omega) and clipped action so far
    eta = list(eta0)
    for i in range(n):
        # What the controller sees: the state d steps ago (the reset state before that), plus noise.
        states.append((th, om))
        th_d, om_d = states[max(0, i - d)]
        y = [th_d + s_th * eta[0] if s_th > 0 else th_d, om_d + s_om * eta[1] if s_om > 0 else om_d]
        if p.observe_torque:
            y.append(tau_prev)
        if p.observe_efference:
            y += [sent[j] if j >= 0 else 0.0 for j in range(i - d, i)]
        seen.append(np.array(y))
        a_raw = actions[i] if actions is not None else policy(np.array(y), i)
        a = np.clip(a_raw, -1.0, 1.0)
        row = iter(draws[i])
        x = next(row)
        tau_nc = p.tau_max * a
        if slow_on:
            z = r * z + p.slow_disturbance * np.sqrt(1 - r * r) * next(row)
        tau = lam * (tau_nc + c * x + (z if slow_on else 0.0)) + (1 - lam) * tau_prev
        out["theta"][i], out["omega"][i], out["action"][i] = th, om, a_raw
        out["tau_nc"][i], out["tau"][i], out["disturbance"][i] = tau_nc, tau, z if slow_on else 0.0
        out["cop"][i] = -(tau - b * om - k * th) / (m * g)
        out["com"][i] = l * np.sin(th)
        out["reward"][i] = -(p.w_theta * th**2 + p.w_omega * om**2 + p.w_tau * a**2)
        sent.append(a)
        k1 = f(th, om, tau)
        k2 = f(th + dt / 2 * k1[0], om + dt / 2 * k1[1], tau)
        k3 = f(th + dt / 2 * k2[0], om + dt / 2 * k2[1], tau)
        k4 = f(th + dt * k3[0], om + dt * k3[1], tau)
        th = th + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        om = om + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        tau_prev = tau
        if s_th > 0:
            eta[0] = next(row)
        if s_om > 0:
            eta[1] = next(row)
    out["seen"] = np.array(seen)
    return out
