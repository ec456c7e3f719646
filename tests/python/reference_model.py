"""A slow, obvious numpy re-implementation of shared/spec/model.md, the reference that
the C++ fast path is checked against: body, RK4, torque noise and filter (or muscle time
constant, one stage or the twitch's two), slow disturbance, sensory delay and noise, efference
copy, and the docs' vision (inverse-variance fusion, at its own delay) and rest tremor."""

import numpy as np


def fused(s, s_visual, eyes_closed):
    """SD of the inverse-variance weighted mean of two estimates with SDs s and s_visual."""
    if eyes_closed or s_visual == 0:
        return s
    return 1.0 / np.sqrt(1.0 / s**2 + 1.0 / s_visual**2) if s > 0 else 0.0


def nonvisual(p):
    """SDs of the non-visual channel's lean and velocity noise: on foam its own and the foam's,
    two independent noises, so their variances add."""
    if not p.on_foam:
        return p.sensory_noise_theta, p.sensory_noise_omega
    return (np.sqrt(p.sensory_noise_theta ** 2 + p.foam_noise_theta ** 2),
            np.sqrt(p.sensory_noise_omega ** 2 + p.foam_noise_omega ** 2))


def rk4_rollout(p, theta0, omega0, actions=None, xi=None, *, policy=None, n=None, z0=0.0, eta0=(0.0, 0.0),
                phi0=0.0):
    """Step the spec's equations in plain numpy; returns a dict of per-step arrays and the
    observations seen. Either open-loop `actions` (n,) or a closed-loop `policy(obs, k)`.
    xi: the step draws, (n,) for the thesis's model or (n, noise_dim) in the spec's order
    xi, zeta, eta_1, eta_2 (a term with zero amplitude has no column). z0, eta0: the reset's
    draws of the disturbance (N m) and of the first observation's sensory noise; phi0 the tremor's
    phase at the first step (rad)."""
    m, l, g, b, k = p.mass, p.length, p.gravity, p.damping, p.stiffness
    inertia = p.inertia if p.inertia > 0 else m * l * l
    dt, c = p.dt, p.noise_amplitude
    lam = 1 - np.exp(-dt / p.muscle_time_constant) if p.muscle_time_constant > 0 else p.filter_factor
    d = int(np.floor(p.sensory_delay / dt + 0.5))  # std::lround: halves away from zero
    vision = not p.eyes_closed and (p.visual_noise_theta > 0 or p.visual_noise_omega > 0)
    e = int(np.floor(p.visual_extra_delay / dt + 0.5)) if vision else 0
    # Inverse-variance weight of the later, visual cue in the fused lean and velocity.
    s_p = nonvisual(p)
    w_vis = [s ** 2 / (s ** 2 + v ** 2) if (e > 0 and v > 0) else 0.0
             for s, v in ((s_p[0], p.visual_noise_theta), (s_p[1], p.visual_noise_omega))]
    r = np.exp(-dt / p.slow_time_constant)
    slow_on = p.slow_disturbance > 0
    r_s = np.exp(-dt / p.sensory_noise_time_constant) if p.sensory_noise_time_constant > 0 else 0.0
    s_th = fused(s_p[0], p.visual_noise_theta, p.eyes_closed)
    s_om = fused(s_p[1], p.visual_noise_omega, p.eyes_closed)
    n = len(actions) if actions is not None else n
    draws = np.asarray(xi, dtype=float).reshape(n, -1)

    def f(th, om, tau):
        return om, (tau + m * g * l * np.sin(th) - b * om - k * th) / inertia

    out = {key: np.empty(n) for key in ("theta", "omega", "action", "tau_nc", "tau", "disturbance", "tremor", "cop",
                                        "com",
                                        "reward")}
    seen = []
    th, om, tau_prev, u, z = theta0, omega0, 0.0, 0.0, z0
    states, sent = [], []  # every pre-step (theta, omega) and clipped action so far
    eta = list(eta0)
    for i in range(n):
        # What the controller sees: the state d steps ago (the reset state before that), plus noise.
        states.append((th, om))
        th_d, om_d = states[max(0, i - d)]
        th_v, om_v = states[max(0, i - d - e)]
        th_d, om_d = (1 - w_vis[0]) * th_d + w_vis[0] * th_v, (1 - w_vis[1]) * om_d + w_vis[1] * om_v
        y = [th_d + s_th * eta[0] if s_th > 0 else th_d, om_d + s_om * eta[1] if s_om > 0 else om_d]
        if p.eyes_closed:  # the weights left to the non-visual channel (docs/model.md)
            y = [p.eyes_closed_weight_theta * y[0], p.eyes_closed_weight_omega * y[1]]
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
        tremor = p.tremor_amplitude * np.sin(phi0 + 2 * np.pi * p.tremor_frequency * i * dt)
        drive = tau_nc + c * x + (z if slow_on else 0.0) + tremor
        if p.muscle_order == 2:  # the twitch: two first-order stages in series
            u = lam * drive + (1 - lam) * u
            drive = u
        tau = lam * drive + (1 - lam) * tau_prev
        out["theta"][i], out["omega"][i], out["action"][i] = th, om, a_raw
        out["tau_nc"][i], out["tau"][i], out["disturbance"][i] = tau_nc, tau, z if slow_on else 0.0
        out["tremor"][i] = tremor
        out["cop"][i] = -(tau - b * om - k * th) / (m * g)
        out["com"][i] = l * np.sin(th)
        out["reward"][i] = -(p.w_theta * th**2 + p.w_omega * om**2 + p.w_tau * a**2
                             + p.w_rate * (a - (sent[-1] if sent else 0.0)) ** 2)
        sent.append(a)
        k1 = f(th, om, tau)
        k2 = f(th + dt / 2 * k1[0], om + dt / 2 * k1[1], tau)
        k3 = f(th + dt / 2 * k2[0], om + dt / 2 * k2[1], tau)
        k4 = f(th + dt * k3[0], om + dt * k3[1], tau)
        th = th + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        om = om + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        tau_prev = tau
        # Coloured sensory noise: eta(t) = r eta(t-1) + sqrt(1 - r^2) zeta(t); white when r = 0.
        for j, on in enumerate((s_th > 0, s_om > 0)):
            if on:
                eta[j] = r_s * eta[j] + np.sqrt(1 - r_s * r_s) * next(row) if r_s > 0 else next(row)
    out["seen"] = np.array(seen)
    return out


# The ML axis: a second pendulum of the same body with its own passive
# stiffness and damping, torque limit, motor noise, slow disturbance, sensory noise and limits,
# and no tremor; everything else shared. Written out here, not taken from the C++ ml_params().
ML_FIELDS = {"damping": "ml_damping", "stiffness": "ml_stiffness", "tau_max": "ml_tau_max",
             "noise_amplitude": "ml_noise_amplitude", "slow_disturbance": "ml_slow_disturbance",
             "slow_time_constant": "ml_slow_time_constant", "sensory_noise_theta": "ml_sensory_noise_theta",
             "sensory_noise_omega": "ml_sensory_noise_omega", "foam_noise_theta": "ml_foam_noise_theta",
             "foam_noise_omega": "ml_foam_noise_omega", "theta_max": "ml_theta_max",
             "theta0_max": "ml_theta0_max", "omega0_max": "ml_omega0_max"}


class _View:
    def __init__(self, p, replace):
        self._p, self._replace = p, replace

    def __getattr__(self, name):
        return self._replace[name] if name in self._replace else getattr(self._p, name)


def ml_view(p):
    """The ML axis's parameters as a one-axis model's: the ml_ fields in place of the AP ones."""
    return _View(p, {**{ap: getattr(p, ml) for ap, ml in ML_FIELDS.items()}, "tremor_amplitude": 0.0})


def ap_view(p):
    return _View(p, {})


def noise_columns(p):
    """Standard-normal draws per step of one axis of p: xi [, zeta] [, eta_1] [, eta_2]."""
    s_p = nonvisual(p)
    s_th = fused(s_p[0], p.visual_noise_theta, p.eyes_closed)
    s_om = fused(s_p[1], p.visual_noise_omega, p.eyes_closed)
    return 1 + (p.slow_disturbance > 0) + (s_th > 0) + (s_om > 0)


def two_axis_rollout(p, theta0, omega0, actions, xi):
    """Both axes from rest states (z, eta = 0, ML upright at rest), open loop: actions (n, 2),
    xi (n, noise_dim) with the AP axis's columns first. Returns (ap, ml) rollouts."""
    k = noise_columns(ap_view(p))
    xi = np.asarray(xi, dtype=float)
    ap = rk4_rollout(ap_view(p), theta0, omega0, actions=actions[:, 0], xi=xi[:, :k])
    ml = rk4_rollout(ml_view(p), 0.0, 0.0, actions=actions[:, 1], xi=xi[:, k:])
    return ap, ml
