"""The model linearised about upright, as a discrete-time linear system, and the exact
stationary cost of any linear policy of its observation (../shared/spec/model.md).

    X[k+1] = A X[k] + B a[k] + G w[k],   y[k] = C X[k],   a[k] = K y[k]
    cost per step  J = E[sum over axes of w_theta theta^2 + w_omega omega^2 + w_tau a^2
                         + w_rate (a - a_prev)^2]
                     = E[X'Q X + 2 X'N a + a'R a]  =  trace(Q(K) S)

where S solves the discrete Lyapunov equation S = A_K S A_K' + G G' of the closed loop
A_K = A + B K C, and w are the step's standard-normal draws. The state X holds everything the
step needs: theta, omega (rad, rad/s); the torque and the twitch's first stage of the previous
step (N m); the slow disturbance of the previous step (N m); the sensory noises of this step
(standard units, scaled by their SDs in C); the d (and d + e) previous (theta, omega) of the
delay line; the d previous actions of the efference copy. A two-axis model's axes do not
interact (spec model.md, "The second axis"): its system is the two axes' side by side, AP's
states, draws and observations first.

The body's sin(theta) is linearised (theta); saturation (|a| <= 1), falls and the tremor are left
out. The pendulum's RK4 step with the torque held over the step is, for this linear body, exactly
theta_omega[k+1] = Phi theta_omega[k] + Gamma tau[k] with Phi and Gamma the RK4 polynomials of
dt M (fourth order), so nothing else is approximated."""

from __future__ import annotations

import copy
import functools
import json
import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from .. import _core
from .params import params_from_dict, params_to_dict
from .simulation import LinearController


@dataclass(frozen=True)
class LinearModel:
    """Shapes: n states, m actions (one per axis), p observations, q draws per step."""

    A: np.ndarray  # (n, n)
    B: np.ndarray  # (n, m) the actions' effect (each action in units of its axis's tau_max)
    G: np.ndarray  # (n, q) the draws' effect
    C: np.ndarray  # (p, n) the observation the policy sees (the trainer's y, before any scaling)
    Q: np.ndarray  # (n, n) the state's part of the cost per step
    R: np.ndarray  # (m, m) the actions' part of the cost per step, a'R a: (w_tau + w_rate) I
    N: np.ndarray  # (n, m) the cross part, 2 X'N a: -w_rate at each axis's previous action
    names: tuple[str, ...]  # (n,) what each state is
    observation: tuple[str, ...]  # (p,)


def _rk4(M: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """RK4 of x' = M x + b tau (tau held) as x[k+1] = Phi x[k] + Gamma_unit tau, with b folded in by
    the caller: Phi = sum_{j<=4} (dt M)^j / j!, and the input's polynomial dt sum_{j<=3} (dt M)^j / (j+1)!."""
    n = M.shape[0]
    h = dt * M
    phi, psi, term = np.eye(n), np.eye(n), np.eye(n)
    for j in range(1, 5):
        term = term @ h / j
        phi = phi + term
        if j < 4:
            psi = psi + term / (j + 1)
    return phi, dt * psi


def axis_params(p: _core.Params) -> list[_core.Params]:
    """Each axis of p as a one-axis model of its own, AP first."""
    if p.axes == 1:
        return [p]
    ap = copy.copy(p)
    ap.ml_axis = False
    return [ap, p.ml_params()]


def linearise(p: _core.Params) -> LinearModel:
    """The model's linear system about upright: its axes' side by side."""
    parts = [_axis_model(q) for q in axis_params(p)]
    if len(parts) == 1:
        return parts[0]
    spelt = [lambda name: name, lambda name: _core.axis_name(name, 1)]
    return LinearModel(*(linalg.block_diag(*(getattr(x, f) for x in parts)) for f in ("A", "B", "G", "C", "Q",
                                                                                     "R", "N")),
                       names=tuple(spell(name) for spell, x in zip(spelt, parts) for name in x.names),
                       observation=tuple(spell(name) for spell, x in zip(spelt, parts) for name in x.observation))


def _axis_model(p: _core.Params) -> LinearModel:
    """One axis's linear system (p has one axis)."""
    m, l, g = p.mass, p.length, p.gravity
    inertia = p.effective_inertia
    dt = p.dt
    lam = p.effective_filter_factor
    seen = _core.SensoryChannel(p)  # the simulator's own delays, fused noise and weights
    d, e = seen.delay, seen.visual_lag
    s_seen = (seen.noise_theta, seen.noise_omega)
    w_vis = (seen.visual_weight_theta, seen.visual_weight_omega)
    weights = (seen.weight_theta, seen.weight_omega)
    r = math.exp(-dt / p.slow_time_constant)
    slow = p.slow_disturbance > 0
    twitch = p.muscle_order == 2
    lag = d + e  # the delay line's length

    names = ["theta", "omega", "tau_prev"] + (["stage_prev"] if twitch else []) + (["z_prev"] if slow else [])
    names += [f"eta_{x}" for x, s in zip(("theta", "omega"), s_seen) if s > 0]
    names += [f"{x}[-{j}]" for j in range(1, lag + 1) for x in ("theta", "omega")]
    efference = p.observe_efference and d > 0
    names += [f"a[-{j}]" for j in range(1, d + 1)] if efference else []
    # The rate term's previous action: the efference copy's newest entry where there is one.
    rate = p.w_rate > 0
    previous = "a[-1]" if efference else "a_prev"
    names += ["a_prev"] if rate and not efference else []
    ix = {name: i for i, name in enumerate(names)}
    n = len(names)
    draws = ["xi"] + (["zeta"] if slow else []) + [f"eta_{x}" for x, s in zip(("theta", "omega"), s_seen) if s > 0]
    q = len(draws)

    # The step: drive = tau_max a + c xi + z[k], z[k] = r z[k-1] + S sqrt(1 - r^2) zeta;
    # (twitch) stage = lam drive + (1 - lam) stage_prev, then tau = lam stage + (1 - lam) tau_prev.
    # z, drive, stage and tau as rows over (X, a, w):
    z_x, z_w = np.zeros(n), np.zeros(q)
    if slow:
        z_x[ix["z_prev"]] = r
        z_w[draws.index("zeta")] = p.slow_disturbance * math.sqrt(1 - r * r)
    drive_x, drive_a, drive_w = z_x.copy(), p.tau_max, z_w.copy()
    drive_w[draws.index("xi")] = p.noise_amplitude
    if twitch:
        stage = (lam * drive_x, lam * drive_a, lam * drive_w)
        stage[0][ix["stage_prev"]] += 1 - lam
    else:
        stage = (drive_x, drive_a, drive_w)
    tau_x, tau_a, tau_w = lam * stage[0], lam * stage[1], lam * stage[2]
    tau_x[ix["tau_prev"]] += 1 - lam

    M = np.array([[0.0, 1.0], [(m * g * l - p.stiffness) / inertia, -p.damping / inertia]])
    phi, psi = _rk4(M, dt)
    gamma = psi @ np.array([0.0, 1.0 / inertia])  # (2,) per N m of torque

    A, B, G = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((n, q))

    def set_row(i, x, a, w):
        A[i], B[i, 0], G[i] = x, a, w

    for k, name in enumerate(("theta", "omega")):
        x = np.zeros(n)
        x[ix["theta"]], x[ix["omega"]] = phi[k]
        set_row(ix[name], x + gamma[k] * tau_x, gamma[k] * tau_a, gamma[k] * tau_w)
    set_row(ix["tau_prev"], tau_x, tau_a, tau_w)
    if twitch:
        set_row(ix["stage_prev"], *stage)
    if slow:
        set_row(ix["z_prev"], z_x, 0.0, z_w)
    for x, s in zip(("theta", "omega"), s_seen):
        if s > 0:
            i = ix[f"eta_{x}"]
            A[i, i] = seen.correlation
            G[i, draws.index(f"eta_{x}")] = seen.innovation
    for j in range(1, lag + 1):  # the delay line shifts by one
        for x in ("theta", "omega"):
            A[ix[f"{x}[-{j}]"], ix[x if j == 1 else f"{x}[-{j - 1}]"]] = 1.0
    if efference:
        B[ix["a[-1]"], 0] = 1.0
        for j in range(2, d + 1):
            A[ix[f"a[-{j}]"], ix[f"a[-{j - 1}]"]] = 1.0
    elif rate:
        B[ix["a_prev"], 0] = 1.0

    # The observation: (1 - w) x[-d] + w x[-d-e] + s eta, times the eyes-closed weight.
    rows, observation = [], []
    for k, x in enumerate(("theta", "omega")):
        c = np.zeros(n)
        delayed = x if d == 0 else f"{x}[-{d}]"
        c[ix[delayed]] += 1 - w_vis[k]
        if w_vis[k] > 0:
            c[ix[f"{x}[-{lag}]"]] += w_vis[k]
        if s_seen[k] > 0:
            c[ix[f"eta_{x}"]] += s_seen[k]
        rows.append(weights[k] * c)
        observation.append(f"y_{x}")
    if p.observe_torque:
        c = np.zeros(n)
        c[ix["tau_prev"]] = 1.0
        rows.append(c)
        observation.append("tau_prev")
    if efference:
        for j in range(d, 0, -1):  # oldest first, as the observation lists them
            c = np.zeros(n)
            c[ix[f"a[-{j}]"]] = 1.0
            rows.append(c)
            observation.append(f"a[-{j}]")
    # The cost: w_theta theta^2 + w_omega omega^2 + w_tau a^2 + w_rate (a - a_prev)^2.
    Q, N = np.zeros((n, n)), np.zeros((n, 1))
    Q[ix["theta"], ix["theta"]], Q[ix["omega"], ix["omega"]] = p.w_theta, p.w_omega
    if rate:
        Q[ix[previous], ix[previous]] = p.w_rate
        N[ix[previous], 0] = -p.w_rate
    R = np.array([[p.w_tau + p.w_rate]])
    return LinearModel(A, B, G, np.array(rows), Q, R, N, tuple(names), tuple(observation))


# Above this size the direct Lyapunov solve (a system of n^2 unknowns) costs seconds and
# gigabytes; a bilinear solution is then refined by doubling instead.
_DIRECT_MAX = 60


def _lyapunov(A: np.ndarray, W: np.ndarray) -> np.ndarray:
    """S = A S A' + W. scipy's bilinear solver warns near the stability boundary, where a search
    may step; its residual is checked here instead, and a poor solution is redone directly (small
    systems) or refined: the error E = A S A' + W - S of S solves the same equation, summed by
    doubling (larger ones)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", linalg.LinAlgWarning)
        S = linalg.solve_discrete_lyapunov(A, W)
        scale = max(np.max(np.abs(S)), 1e-300)
        residual = np.max(np.abs(A @ S @ A.T + W - S))
        if residual <= 1e-9 * scale:
            return S
        if A.shape[0] <= _DIRECT_MAX:
            return linalg.solve_discrete_lyapunov(A, W, method="direct")
        E, Ak = A @ S @ A.T + W - S, A.copy()
        for _ in range(60):  # S += sum_k A^k E A'^k, 2^60 terms at most
            S = S + E
            E = Ak @ E @ Ak.T
            Ak = Ak @ Ak
            if np.max(np.abs(E)) <= 1e-12 * scale:
                break
    return S


# A closed loop whose spectral radius is this close to 1 counts as unstable: its stationary
# covariance grows as 1 / (1 - radius^2) and cannot be solved for reliably.
STABILITY_MARGIN = 1e-7


def _stable(A: np.ndarray) -> bool:
    return bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0 - STABILITY_MARGIN)


def _policy_cost(model: LinearModel, KC: np.ndarray) -> np.ndarray:
    """Q_K, the state's cost per step X'Q_K X under a = KC X: Q + (KC)'R KC + N KC + (N KC)'."""
    NKC = model.N @ KC
    return model.Q + KC.T @ model.R @ KC + NKC + NKC.T


def _gain(model: LinearModel, K) -> np.ndarray:
    """K as (m, p); a one-action model also takes (p,)."""
    K = np.asarray(K, dtype=float)
    K = K.reshape(1, -1) if K.ndim == 1 else K
    if K.shape != (model.B.shape[1], model.C.shape[0]):
        raise ValueError(f"a policy of this model has shape ({model.B.shape[1]}, {model.C.shape[0]}), got {K.shape}")
    return K


def closed_loop(model: LinearModel, K) -> np.ndarray:
    """A + B K C for a policy a = K y, K (m, p)."""
    return model.A + model.B @ _gain(model, K) @ model.C


def policy_gain(act, n_obs: int, h: float = 1e-5) -> np.ndarray:
    """(m, n_obs): a policy's gain about upright, d action / d observation at the zero
    observation by central differences, `act` mapping an observation (n_obs,) to its action (m,):
    the linear policy it is near upright (through an odd actor's kinks at 0, where the one-sided
    derivatives differ, their mean)."""
    columns = []
    for i in range(n_obs):
        e = np.zeros(n_obs)
        e[i] = h
        columns.append((np.atleast_1d(np.asarray(act(e), dtype=float)) -
                        np.atleast_1d(np.asarray(act(-e), dtype=float))) / (2 * h))
    return np.array(columns).T


def axis_spectral_radii(p: _core.Params, K) -> list[float]:
    """Per axis, the spectral radius of that axis's linearised closed loop under a = K y (K
    (axes, n) over the whole observation; gains from one axis's observation to the other's
    action left out): above 1, that axis's loop grows away from upright."""
    K = np.atleast_2d(np.asarray(K, dtype=float))
    layout = p.observation_layout()
    radii = []
    for axis, q in enumerate(axis_params(p)):
        columns = [i for i, entry in enumerate(layout) if entry[2] == axis]
        radii.append(float(np.max(np.abs(np.linalg.eigvals(closed_loop(_axis_model(q), K[axis, columns]))))))
    return radii


def upright_radii(p: _core.Params, actor) -> list[float]:
    """Per axis, the spectral radius of the loop under a policy's gain at upright (policy_gain of
    actor.forward): above 1 the policy holds only by its nonlinearity, in a limit cycle or a
    drift, or falls."""
    return axis_spectral_radii(p, policy_gain(actor.forward, p.observation_dim))


def stationary_cost(model: LinearModel, K) -> float:
    """The cost per step of a = K y in the stationary state; inf if the closed loop is unstable."""
    A_K = closed_loop(model, K)
    if not _stable(A_K):
        return math.inf
    S = _lyapunov(A_K, model.G @ model.G.T)
    KC = _gain(model, K) @ model.C
    return float(np.trace(_policy_cost(model, KC) @ S))


def reset_covariance(p: _core.Params) -> np.ndarray:
    """The covariance of the state X at a reset (Model::initial_state): theta and omega uniform in
    +-theta0_max and +-omega0_max, the delay line holding them, the slow disturbance and the sensory
    noises drawn from their stationary laws; the torque, twitch and efference copy at 0."""
    parts = []
    for q in axis_params(p):
        names = _axis_model(q).names
        var = {"theta": q.theta0_max ** 2 / 3, "omega": q.omega0_max ** 2 / 3}
        S0 = np.zeros((len(names), len(names)))
        for x, v in var.items():
            same = [i for i, name in enumerate(names) if name == x or name.startswith(x + "[")]
            S0[np.ix_(same, same)] = v
        for i, name in enumerate(names):
            if name == "z_prev":
                S0[i, i] = q.slow_disturbance ** 2
            elif name.startswith("eta_"):
                S0[i, i] = 1.0
        parts.append(S0)
    return linalg.block_diag(*parts)


def episode_cost(model: LinearModel, K, steps: int, initial: np.ndarray) -> float:
    """The expected mean cost over the first `steps` steps of a run from a reset with covariance
    `initial` (reset_covariance): what an evaluation's mean cost per step measures, the recovery
    from the reset included. With S_k = S + A^k (S_0 - S) A'^k and X = A X A' + (S_0 - S),
    sum_{k<T} S_k = T S + X - A^T X A'^T. inf if the closed loop is unstable."""
    K = _gain(model, K)
    A_K = closed_loop(model, K)
    if not _stable(A_K):
        return math.inf
    S = _lyapunov(A_K, model.G @ model.G.T)
    X = _lyapunov(A_K, initial - S)
    A_T = np.linalg.matrix_power(A_K, steps)
    KC = K @ model.C
    Q_K = _policy_cost(model, KC)
    return float(np.trace(Q_K @ S) + np.trace(Q_K @ (X - A_T @ X @ A_T.T)) / steps)


def pd_policy(model: LinearModel, p: _core.Params, kp, kd) -> np.ndarray:
    """The classical PD as a linear policy of the observation, a = (-kp y_theta - kd y_omega) / tau_max
    on each axis and zeros for the rest of y: gains in N m/rad and N m s/rad, one per axis (a
    number for every axis alike). Shape (p,) for one axis, (m, p) for two."""
    axes = axis_params(p)
    kp, kd = np.broadcast_to(kp, len(axes)), np.broadcast_to(kd, len(axes))
    K = np.zeros((len(axes), len(model.observation)))
    for a, q in enumerate(axes):
        K[a, model.observation.index(_core.axis_name("y_theta", a))] = -kp[a] / q.tau_max
        K[a, model.observation.index(_core.axis_name("y_omega", a))] = -kd[a] / q.tau_max
    return K[0] if len(axes) == 1 else K


def cost_and_gradient(model: LinearModel, K) -> tuple[float, np.ndarray]:
    """stationary_cost and its gradient in K, shaped as K: with P from the dual Lyapunov equation
    P = A_K' P A_K + Q_K, dJ/dK = 2 (R K C S C' + N' S C' + B' P A_K S C') (static output feedback)."""
    shape = np.shape(K)
    K = _gain(model, K)
    A_K = closed_loop(model, K)
    if not _stable(A_K):
        return math.inf, np.zeros(shape)
    KC = K @ model.C
    Q_K = _policy_cost(model, KC)
    S = _lyapunov(A_K, model.G @ model.G.T)
    P = _lyapunov(A_K.T, Q_K)
    grad = 2.0 * (model.R @ K @ model.C @ S @ model.C.T + model.N.T @ S @ model.C.T
                  + model.B.T @ P @ A_K @ S @ model.C.T)
    return float(np.trace(Q_K @ S)), grad.reshape(shape)


def run_covariance(model: LinearModel, K, steps: int, initial: np.ndarray) -> np.ndarray:
    """The state's second moment averaged over the first `steps` steps of runs from a reset of
    covariance `initial`: S + (X - A^T X A'^T) / steps (episode_cost's terms), the states an
    evaluation (or a replay buffer of such runs) holds."""
    A_K = closed_loop(model, K)
    S = _lyapunov(A_K, model.G @ model.G.T)
    X = _lyapunov(A_K, initial - S)
    A_T = np.linalg.matrix_power(A_K, steps)
    return S + (X - A_T @ X @ A_T.T) / steps


def policy_gradient(model: LinearModel, K, gamma: float, *, steps: int | None = None,
                    initial: np.ndarray | None = None) -> np.ndarray:
    """The deterministic policy gradient of a = K y with an exact critic of the return discounted
    by gamma per step (Silver et al. 2014): the gradient in K' at K' = K of E_X[Q_K(X, K' C X)],
    the states X held at their law under K (stationary, or with `steps` and `initial` averaged
    over runs from the reset, run_covariance), shaped as K. With Q_K(X, a) = c(X, a) + gamma E
    V_K(X') and V_K(X) = X'P X, P = Q_K + gamma A_K' P A_K: 2 (R K C S C' + N' S C' + gamma B' P
    A_K S C'). At gamma = 1 over stationary states it is cost_and_gradient's exact gradient; where
    it vanishes, actor-critic learning with a perfect critic would stop. inf entries if the closed
    loop is unstable."""
    shape = np.shape(K)
    K = _gain(model, K)
    A_K = closed_loop(model, K)
    if not _stable(A_K):
        return np.full(shape, math.inf)
    KC = K @ model.C
    S = _lyapunov(A_K, model.G @ model.G.T) if steps is None else run_covariance(model, K, steps, initial)
    P = _lyapunov(math.sqrt(gamma) * A_K.T, _policy_cost(model, KC))
    grad = 2.0 * (model.R @ K @ model.C @ S @ model.C.T + model.N.T @ S @ model.C.T
                  + gamma * model.B.T @ P @ A_K @ S @ model.C.T)
    return grad.reshape(shape)


def exact_critic_policy(model: LinearModel, K0, gamma: float, *, steps: int | None = None,
                        initial: np.ndarray | None = None, rate: float = 1e-3, tol: float = 1e-3,
                        max_iterations: int = 50000) -> Optimum:
    """Where actor-critic learning with an exact critic of the gamma-discounted return stops, from
    a stabilising linear policy K0: steps K <- K - rate g |K0|^2 / J0 along policy_gradient g over
    the policy's own states (stationary, or with `steps` and `initial` those of runs from the
    reset), each entry's step scaled by its start's size (entries zero in K0 stay zero), until
    |g |K0|| / J0 < tol. Its cost is the matching undiscounted one (stationary_cost, or
    episode_cost): what discounting alone costs on the objective the floors measure. A step that
    would leave the stable set is undone, as every step that does not lower |g|. Raises
    ValueError if K0 does not stabilise the model."""
    K0 = _gain(model, K0)

    def cost(K):
        return stationary_cost(model, K) if steps is None else episode_cost(model, K, steps, initial)

    J0 = cost(K0)
    if not math.isfinite(J0):
        raise ValueError("exact_critic_policy: the starting policy does not stabilise the model")
    scale = np.abs(K0)

    def gradient(K):
        g = policy_gradient(model, K, gamma, steps=steps, initial=initial)
        return g, (float(np.linalg.norm(g * scale)) / J0 if np.all(np.isfinite(g)) else math.inf)

    # The step grows by 1.2 while the gradient's norm falls, and halves (the step undone) when it
    # does not: the flow's path, at far fewer Lyapunov solves than a fixed small step.
    K = K0.copy()
    g, norm = gradient(K)
    for _ in range(max_iterations):
        if norm < tol:
            break
        trial = K - rate * g * scale ** 2 / J0
        g_trial, norm_trial = gradient(trial)
        if norm_trial < norm:
            K, g, norm, rate = trial, g_trial, norm_trial, rate * 1.2
        else:
            rate *= 0.5
            if rate < 1e-12:
                break
    return Optimum(K, cost(K), norm)


def static_controller(K) -> LinearController:
    """The policy a = K y as a controller that simulate runs (no state of its own)."""
    K = np.atleast_2d(np.asarray(K, dtype=float))
    m, p = K.shape
    return LinearController(F=np.zeros((0, 0)), E=np.zeros((0, p)), H=np.zeros((m, 0)), D=K)


@dataclass(frozen=True)
class Optimum:
    K: np.ndarray  # (p,), or (m, p) with two axes: the policy a = K y
    cost: float  # its stationary cost per step
    gradient_norm: float  # |dJ/dK| over the free entries at the optimum, relative to |K| J


def _episode_cost_and_gradient(model: LinearModel, K, steps: int, initial: np.ndarray, scale: np.ndarray,
                               free: np.ndarray) -> tuple[float, np.ndarray]:
    """episode_cost and its gradient over the free entries (central differences of 1e-6 of each
    entry's scale: the cost is smooth in K inside the stable set)."""
    J = episode_cost(model, K, steps, initial)
    if not math.isfinite(J):
        return J, np.zeros(int(free.sum()))
    grad = []
    for i, h in zip(np.flatnonzero(free), 1e-6 * scale):
        up, down = K.copy(), K.copy()
        up.flat[i] += h
        down.flat[i] -= h
        grad.append((episode_cost(model, up, steps, initial) - episode_cost(model, down, steps, initial)) / (2 * h))
    return J, np.array(grad)


def best_linear_policy(model: LinearModel, K0, free=None, *, steps: int | None = None,
                       initial: np.ndarray | None = None) -> Optimum:
    """The least cost over the linear policies a = K y whose entries outside `free` (a boolean mask
    shaped as K0; default all) stay at K0's, from a stabilising K0 (BFGS). The cost is the
    stationary one (exact gradient), or with `steps` the mean over runs of that many steps from a
    reset of covariance `initial` (episode_cost; default reset_covariance's). free = the PD's two
    entries gives the best PD on the delayed observation; all of them, the best memoryless linear
    policy of the observation."""
    K0 = np.asarray(K0, dtype=float)
    free = np.ones(K0.shape, dtype=bool) if free is None else np.asarray(free, dtype=bool).reshape(K0.shape)
    scale = np.where(np.abs(K0[free]) > 0, np.abs(K0[free]), 1.0)  # each entry in units of its start
    if steps is None:
        def cost(K):
            J, g = cost_and_gradient(model, K)
            return J, g[free]
    else:
        if initial is None:
            raise ValueError("best_linear_policy: an episode cost needs the reset's covariance (reset_covariance)")

        def cost(K):
            return _episode_cost_and_gradient(model, K, steps, initial, scale, free)
    J0, _ = cost(K0)
    if not math.isfinite(J0):
        raise ValueError("best_linear_policy: the starting policy does not stabilise the model")

    def f(u):
        K = K0.copy()
        K[free] = u * scale
        J, g = cost(K)
        if not math.isfinite(J):
            return 1e6, np.zeros(u.size)  # outside the stable set: far above every stable cost (J/J0 < 1e6)
        return J / J0, g * scale / J0

    from scipy import optimize

    res = optimize.minimize(f, K0[free] / scale, jac=True, method="BFGS", options={"gtol": 1e-9, "maxiter": 5000})
    K = K0.copy()
    K[free] = res.x * scale
    J, g = cost(K)
    return Optimum(K, J, float(np.linalg.norm(g * np.abs(K[free]).clip(1e-12)) / J))


@dataclass(frozen=True)
class Lqg:
    """The LQG controller of the linear model: a Kalman filter over the whole state X (delay
    line, muscle, slow disturbance, sensory noise), and the LQR gain on its filtered estimate."""

    L: np.ndarray  # (m, n) LQR: a = -L X_hat[k|k]
    M: np.ndarray  # (n, p) Kalman gain: X_hat[k|k] = X_hat[k|k-1] + M (y - C X_hat[k|k-1])
    cost: float  # its stationary cost per step (exact, from the closed loop of plant and filter)
    lqr_cost: float  # the cost of the same LQR gain on the true state: what full knowledge would buy
    controller: LinearController  # the same as a controller that simulate runs, z = X_hat[k|k-1]


def lqg(model: LinearModel, *, measurement_floor: float = 1e-9, initial: np.ndarray | None = None) -> Lqg:
    """The cost floor of any causal controller of the linear model (LQG: the separation principle).
    The observation has no noise of its own (the sensory noise is a state), so the filter's
    measurement covariance is `measurement_floor` times the observations' variance scale, enough for the
    Riccati equation and far below every noise of the model (raised by factors of 100, at most three
    times, where the Riccati solver cannot order that pencil). The controller's filter starts from
    the reset's law `initial` (reset_covariance): its first estimate is E[X | y[0]], so that a lean at
    the reset is seen as a lean rather than as a filter error; without it, from 0."""
    A, B, C, W = model.A, model.B, model.C, model.G @ model.G.T
    n = A.shape[0]
    R, N = model.R, model.N
    P = linalg.solve_discrete_are(A, B, model.Q, R, s=N)
    L = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + N.T)
    scale = max(float(np.max(np.abs(C @ _lyapunov(A - B @ L, W) @ C.T))), 1e-300)
    for attempt in range(4):  # a noiseless delayed observation can leave the Riccati pencil too
        # ill-conditioned at the smallest floor; the cost moves by far less than 1% per factor 100
        V = measurement_floor * 100.0 ** attempt * scale * np.eye(C.shape[0])
        try:
            Sigma = linalg.solve_discrete_are(A.T, C.T, W, V)  # the prior covariance X[k|k-1]
            M = Sigma @ C.T @ np.linalg.inv(C @ Sigma @ C.T + V)
            if _stable((np.eye(n) - M @ C) @ A):  # a filter whose error decays: the solution holds
                break
        except (ValueError, np.linalg.LinAlgError):
            pass
        if attempt == 3:
            raise np.linalg.LinAlgError("lqg: the Kalman filter's Riccati equation has no usable solution, up to a "
                                        f"measurement floor of {measurement_floor * 100.0 ** attempt:g}")
    # Plant and filter together, state (X, X_hat[k|k-1]): a = F (X, X_hat).
    I = np.eye(n)
    F = -L @ np.hstack([M @ C, I - M @ C])
    top = np.hstack([A, np.zeros((n, n))]) + B @ F
    bottom = (A - B @ L) @ np.hstack([M @ C, I - M @ C])
    A_cl = np.vstack([top, bottom])
    G_cl = np.vstack([model.G, np.zeros_like(model.G)])
    S = _lyapunov(A_cl, G_cl @ G_cl.T)
    Q_cl = np.zeros((2 * n, 2 * n))
    Q_cl[:n, :n] = model.Q
    N_cl = np.vstack([N, np.zeros_like(N)])
    Q_cl += F.T @ R @ F + N_cl @ F + F.T @ N_cl.T
    S_lqr = _lyapunov(A - B @ L, W)
    lqr_cost = float(np.trace(_policy_cost(model, -L) @ S_lqr))
    # As a controller of y with z = X_hat[k|k-1]: X_hat[k|k] = (I - M C) z + M y, a = -L X_hat[k|k],
    # z' = A X_hat[k|k] + B a.
    closed = A - B @ L
    # From a reset of covariance S_0, the prior z[0] = S_0 C' (C S_0 C' + V)^-1 y[0]: the filter's
    # correction of it by the steady gain M is then of the order of V, so the first estimate is
    # E[X | y[0]].
    Z = None if initial is None else initial @ C.T @ np.linalg.inv(C @ initial @ C.T + V)
    controller = LinearController(F=closed @ (I - M @ C), E=closed @ M, H=-L @ (I - M @ C), D=-L @ M, Z=Z)
    return Lqg(L, M, float(np.trace(Q_cl @ S)), lqr_cost, controller)


def with_observation_history(model: LinearModel, initial: np.ndarray, lags) -> tuple[LinearModel, np.ndarray]:
    """The model whose observation also holds y[k - lag] for each lag (steps, >= 1), as an actor
    with that much memory of its observations would see it: a shift register of the past
    observations joins the state. With it, the reset's covariance `initial` extended so that the
    past observations equal the reset's (the reset holds the body still, as the delay line does).
    Returns (model, initial)."""
    lags = sorted({int(x) for x in lags})
    if not lags or lags[0] < 1:
        raise ValueError(f"with_observation_history: lags must be >= 1 steps, got {lags}")
    n, p, depth = model.A.shape[0], model.C.shape[0], lags[-1]
    size = n + depth * p
    A = np.zeros((size, size))
    A[:n, :n] = model.A
    A[n:n + p, :n] = model.C  # the register's first slot takes this step's y
    for j in range(1, depth):
        A[n + j * p:n + (j + 1) * p, n + (j - 1) * p:n + j * p] = np.eye(p)
    rows = [np.hstack([model.C, np.zeros((p, depth * p))])]
    for lag in lags:  # slot lag - 1 holds y[k - lag]
        r = np.zeros((p, size))
        r[:, n + (lag - 1) * p:n + lag * p] = np.eye(p)
        rows.append(r)
    pad = np.zeros((depth * p, model.B.shape[1]))
    extended = LinearModel(
        A, np.vstack([model.B, pad]), np.vstack([model.G, np.zeros((depth * p, model.G.shape[1]))]), np.vstack(rows),
        linalg.block_diag(model.Q, np.zeros((depth * p, depth * p))), model.R, np.vstack([model.N, pad]),
        model.names + tuple(f"{o}@{j}" for j in range(1, depth + 1) for o in model.observation),
        model.observation + tuple(f"{o}[-{lag}]" for lag in lags for o in model.observation))
    T = np.vstack([np.eye(n)] + [model.C] * depth)
    return extended, T @ initial @ T.T


def lqg_controller(p: _core.Params) -> Lqg:
    """The LQG controller of p's linearised model, its filter started from p's reset: the one that
    simulate runs from a reset. Two axes: each axis's own, side by side (the axes do not interact
    and their draws are independent, so this is the two-axis system's LQG, at a quarter of the
    size of its closed loop)."""
    parts = [lqg(linearise(q), initial=reset_covariance(q)) for q in axis_params(p)]
    if len(parts) == 1:
        return parts[0]
    c = [x.controller for x in parts]
    block = linalg.block_diag
    controller = LinearController(F=block(*(x.F for x in c)), E=block(*(x.E for x in c)), H=block(*(x.H for x in c)),
                                  D=block(*(x.D for x in c)), Z=block(*(x.Z for x in c)))
    return Lqg(block(*(x.L for x in parts)), block(*(x.M for x in parts)), sum(x.cost for x in parts),
               sum(x.lqr_cost for x in parts), controller)


# Starting PDs for the search, in units of m g l (kp) and m g l s (kd): the first that stabilises
# the linear model is used. The small ones last: an axis whose passive stiffness alone holds it
# (above m g l) can be pushed over by the large ones through its delay.
_START_GAINS = ((1.5, 0.5), (1.2, 0.3), (2.0, 0.7), (1.1, 0.2), (3.0, 1.0), (1.05, 0.1), (0.5, 0.2), (0.3, 0.1),
                (0.0, 0.0))


def best_static_policy(p: _core.Params, steps: int | None = None) -> Optimum:
    """The floor of a memoryless linear controller of p's observation on p's own objective: the
    best PD first (best_pd_policy), then every entry of K free from it. The cost is the stationary
    one, or with `steps` the mean over runs of that many steps from p's reset (episode_cost: what
    an evaluation of runs that long measures). It needs a torque cost (w_tau > 0): without one,
    the linear model's best gains grow without bound, as the saturation that would stop them is
    left out. Two axes: each axis's own floor, their policies side by side (the axes do not
    interact and their draws are independent, so a gain from one axis's observation to the other's
    action only adds that axis's noise)."""
    if not p.w_tau > 0:
        raise ValueError("best_static_policy: w_tau is 0, so the linear floor is unbounded (no saturation here)")

    def axis(q):
        model, initial = linearise(q), None if steps is None else reset_covariance(q)
        return best_linear_policy(model, _best_pd_axis(q, steps).K, steps=steps, initial=initial)

    return _side_by_side([axis(q) for q in axis_params(p)])


def best_pd_policy(p: _core.Params, steps: int | None = None) -> Optimum:
    """The best PD on p's delayed observation (each axis's kp and kd free, from the first of
    _START_GAINS that stabilises it), on the stationary cost or, with `steps`, on runs from p's reset."""
    return _side_by_side([_best_pd_axis(q, steps) for q in axis_params(p)])


def _side_by_side(parts: list[Optimum]) -> Optimum:
    if len(parts) == 1:
        return parts[0]
    return Optimum(linalg.block_diag(*(x.K for x in parts)), sum(x.cost for x in parts),
                   max(x.gradient_norm for x in parts))


def _best_pd_axis(p: _core.Params, steps: int | None) -> Optimum:
    model = linearise(p)
    initial = None if steps is None else reset_covariance(p)
    mgl = p.mass * p.gravity * p.length
    for kp, kd in _START_GAINS:
        K0 = pd_policy(model, p, kp * mgl, kd * mgl)
        if math.isfinite(stationary_cost(model, K0)):
            break
    else:
        raise ValueError("best_static_policy: no starting PD stabilises the linear model")
    pd_only = np.zeros(K0.size, dtype=bool)
    pd_only[:2] = True
    return best_linear_policy(model, K0, free=pd_only, steps=steps, initial=initial)


@functools.lru_cache(maxsize=64)
def _runs_optimum(params_json: str, steps: int) -> Optimum:
    return best_static_policy(params_from_dict(json.loads(params_json)), steps=steps)


def runs_optimum(p: _core.Params, seconds: float) -> Optimum:
    """The best static linear policy over runs of `seconds` from p's reset (remembered per model,
    as a sweep asks it once per seed): its cost is the floor an evaluation is measured against,
    its gain the start of an actor with train.init_policy best_static."""
    return _runs_optimum(json.dumps(params_to_dict(p), sort_keys=True), int(round(seconds / p.dt)))


def runs_floor(p: _core.Params, seconds: float) -> float:
    """runs_optimum's mean cost per step: the floor that an evaluation's mean cost per step is
    measured against."""
    return runs_optimum(p, seconds).cost
