"""The linearised model: it steps as the numpy reference model does at small angles (same draws,
same policy), and its stationary cost of a linear policy equals long simulations' mean cost."""

import pathlib

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.model import linear
from pendulum_core.model.params import preset_controller
from reference_model import noise_columns, rk4_rollout

EPS = 1e-6  # noise scale: sin(theta) = theta to 1e-13 relative


def _small(preset, **changes):
    """A preset with every noise scaled by EPS, so the run stays within micro-radians."""
    base = pc.make_params(preset=preset, **changes)
    scaled = {k: getattr(base, k) * EPS for k in ("noise_amplitude", "slow_disturbance", "sensory_noise_theta",
                                                  "sensory_noise_omega", "visual_noise_theta", "visual_noise_omega")}
    return pc.make_params(preset=preset, **changes, **scaled), base


@pytest.mark.parametrize("preset, changes", [
    ("young_adult", {"observe_efference": True, "observe_torque": True}),  # the twitch
    ("delayed", {"sensory_noise_time_constant": 0.5}),  # one stage, coloured sensory noise
    ("young_adult_eyes_open", {"visual_extra_delay": 0.05, "observe_efference": True}),  # vision later
    ("young_adult_eyes_closed", {}),  # the eyes-closed weights
])
def test_the_linear_model_steps_as_the_reference_model_does(preset, changes):
    p, _ = _small(preset, **changes)
    model = linear.linearise(p)
    rng = np.random.default_rng(3)
    n = 400
    draws = rng.standard_normal((n, noise_columns(p)))
    assert model.G.shape[1] == draws.shape[1]
    # A linear policy of all of y: the preset's PD, and small weights on the rest of y.
    gains = preset_controller(preset)
    mgl = p.mass * p.gravity * p.length
    K = linear.pd_policy(model, p, gains["kp"] * mgl, gains["kd"] * mgl)
    K[2:] = rng.normal(0.0, 1e-3, K.size - 2)
    assert np.max(np.abs(np.linalg.eigvals(linear.closed_loop(model, K)))) < 1.0
    z0, eta0 = 0.3 * EPS, (0.5, -0.2)
    theta0, omega0 = 2 * EPS, -EPS
    ref = rk4_rollout(p, theta0, omega0, policy=lambda y, k: float(K @ y), xi=draws, n=n, z0=z0, eta0=eta0)
    x = np.zeros(len(model.names))  # the reset: the delay line holds the reset state, no actions yet
    ix = {name: i for i, name in enumerate(model.names)}
    for name, v in (("theta", theta0), ("omega", omega0), ("z_prev", z0),
                    ("eta_theta", eta0[0]), ("eta_omega", eta0[1])):
        if name in ix:
            x[ix[name]] = v
    for name in model.names:
        if name.startswith(("theta[", "omega[")):
            x[ix[name]] = theta0 if name.startswith("theta") else omega0
    thetas, seen = [], []
    for k in range(n):
        y = model.C @ x
        seen.append(y)
        thetas.append(x[ix["theta"]])
        x = model.A @ x + model.B[:, 0] * float(K @ y) + model.G @ draws[k]
    scale = np.max(np.abs(ref["theta"]))
    assert scale > EPS / 10  # the run moved
    np.testing.assert_allclose(thetas, ref["theta"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(np.array(seen), ref["seen"], rtol=0, atol=1e-9 * np.max(np.abs(ref["seen"])))


@pytest.mark.parametrize("preset, changes", [
    ("young_adult", {}),
    ("delayed", {}),
    ("young_adult", {"w_omega": 0.045, "w_tau": 0.123, "observe_efference": True}),  # the default's objective
    ("young_adult", {"w_omega": 0.045, "w_tau": 0.123, "w_rate": 20.0}),  # a cost on the command's change
])
def test_the_stationary_cost_is_the_mean_cost_of_long_simulations(preset, changes):
    """The fitted PD's analytic cost per step against the mean of -reward over 768 runs of 400 s
    after 10 s (a standard error of at most 1.4% of the mean, with a slow disturbance correlated
    over 25 s): within 3%."""
    p = pc.make_params(preset=preset, **changes)
    gains = preset_controller(preset) or {"kp": 1.5, "kd": 0.5}
    mgl = p.mass * p.gravity * p.length
    model = linear.linearise(p)
    cost = linear.stationary_cost(model, linear.pd_policy(model, p, gains["kp"] * mgl, gains["kd"] * mgl))
    ctl = pc.ClassicalController.relative(p, gains["kp"], gains["kd"])
    runs = [pc.simulate(p, policy=ctl, duration=410.0, seed=500 + s) for s in range(768)]
    assert not any(r.terminated for r in runs)
    per_run = np.array([np.mean(-r.reward[1000:]) for r in runs])
    assert np.std(per_run) / np.sqrt(per_run.size) < 0.014 * per_run.mean()
    assert cost == pytest.approx(per_run.mean(), rel=0.03)


def test_an_unstable_policy_costs_infinity_and_the_thesis_has_no_floor():
    p = pc.make_params(preset="young_adult")
    model = linear.linearise(p)
    assert linear.stationary_cost(model, np.zeros(len(model.observation))) == float("inf")  # no control: it falls
    with pytest.raises(ValueError, match="w_tau is 0"):  # the thesis's objective: no torque cost, no floor
        linear.best_static_policy(pc.make_params(preset="thesis"))


def test_the_cost_of_runs_from_the_reset_equals_simulations():
    """episode_cost: the mean cost of runs of T steps from the reset's law, the recovery from the
    reset lean included, against 400 simulated runs of each length (standard error about 2-3%)."""
    p = pc.make_params(preset="young_adult", w_omega=0.045, w_tau=0.123)
    model = linear.linearise(p)
    mgl = p.mass * p.gravity * p.length
    K = linear.pd_policy(model, p, 1.5 * mgl, 0.5 * mgl)
    for steps in (500, 3000):
        analytic = linear.episode_cost(model, K, steps, linear.reset_covariance(p))
        runs = np.array([np.mean(-pc.simulate(p, policy=linear.static_controller(K), n_steps=steps, seed=s).reward)
                         for s in range(400)])
        se = runs.std() / np.sqrt(runs.size)
        assert abs(runs.mean() - analytic) < 3 * se, (steps, runs.mean() / analytic, se / analytic)
    # Long runs tend to the stationary cost; the reset's lean costs more than quiet standing.
    stationary = linear.stationary_cost(model, K)
    assert linear.episode_cost(model, K, 10 ** 9, linear.reset_covariance(p)) == pytest.approx(stationary, rel=1e-4)
    assert linear.episode_cost(model, K, 3000, linear.reset_covariance(p)) > stationary


def test_a_static_linear_policy_runs_in_the_simulator_as_the_classical_pd():
    p = pc.make_params(preset="young_adult", observe_efference=True)
    model = linear.linearise(p)
    mgl = p.mass * p.gravity * p.length
    pd = pc.simulate(p, policy=pc.ClassicalController.relative(p, 1.2, 0.35), duration=20.0, seed=4)
    static = pc.simulate(p, policy=linear.static_controller(linear.pd_policy(model, p, 1.2 * mgl, 0.35 * mgl)),
                         duration=20.0, seed=4)
    np.testing.assert_allclose(static.action, pd.action, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="D must have shape"):
        pc.simulate(p, policy=linear.static_controller(np.zeros(3)), duration=1.0)


def test_two_axes_are_their_axes_side_by_side():
    """A two-axis model's system is its AP and ML axes' (Params.ml_params) block by block; its floor
    is the sum of theirs, with no gain across axes; and the floor and LQG, run in the simulator on
    both axes from the reset, cost what the linear model says (40 runs of 300 s, after 10 s)."""
    p = pc.make_params(preset="young_adult_2d", w_omega=0.045, w_tau=0.123)
    model = linear.linearise(p)
    ap, ml = (linear.linearise(q) for q in linear.axis_params(p))
    n = ap.A.shape[0]
    np.testing.assert_array_equal(model.A[:n, :n], ap.A)
    np.testing.assert_array_equal(model.A[n:, n:], ml.A)
    assert not model.A[:n, n:].any() and not model.A[n:, :n].any()
    assert model.observation == ap.observation + tuple(f"{name}_ml" for name in ml.observation)
    assert model.G.shape[1] == p.noise_dim and model.B.shape[1] == 2
    best = linear.best_static_policy(p)
    parts = [linear.best_static_policy(q) for q in linear.axis_params(p)]
    assert best.cost == pytest.approx(sum(x.cost for x in parts), rel=1e-12)
    assert best.K.shape == (2, len(model.observation)) and not best.K[0, len(ap.observation):].any()
    J, grad = linear.cost_and_gradient(model, best.K)
    assert J == pytest.approx(best.cost, rel=1e-12)
    # A gain across axes is not wanted: the cost does not fall along one, to first order.
    cross = np.concatenate([grad[0, len(ap.observation):], grad[1, :len(ap.observation)]])
    assert np.abs(cross).max() * np.abs(best.K).max() / J < 1e-8
    control = linear.lqg_controller(p)  # each axis's own LQG, side by side: the whole system's
    assert control.cost == pytest.approx(linear.lqg(model).cost, rel=0.01)
    assert control.lqr_cost == pytest.approx(linear.lqg(model).lqr_cost, rel=1e-6)
    assert control.lqr_cost < control.cost < best.cost
    costs = []
    for s in range(40):
        run = pc.simulate(p, policy=control.controller, duration=300.0, seed=s)
        assert not run.terminated  # the filter starts from the reset's law: the reset lean does not topple it
        costs.append(np.mean(-run.reward[1000:]))
    assert np.mean(costs) == pytest.approx(control.cost, rel=max(0.03, 3 * np.std(costs) / np.sqrt(40) / control.cost))


def _fitted_pd(preset="young_adult", **changes):
    p = pc.make_params(preset=preset, **changes)
    gains = preset_controller(preset)
    mgl = p.mass * p.gravity * p.length
    model = linear.linearise(p)
    return p, model, linear.pd_policy(model, p, gains["kp"] * mgl, gains["kd"] * mgl)


@pytest.mark.parametrize("w_rate", [0.0, 20.0])
def test_the_cost_gradient_is_the_finite_difference_of_the_cost(w_rate):
    p, model, K = _fitted_pd(w_omega=0.045, w_tau=0.123, w_rate=w_rate, observe_efference=True)
    K = K + np.r_[0.0, 0.0, np.linspace(-0.01, 0.01, K.size - 2)]
    J, g = linear.cost_and_gradient(model, K)
    assert J == pytest.approx(linear.stationary_cost(model, K), rel=1e-12)
    for i in (0, 1, 5, K.size - 1):
        h = 1e-4 * max(abs(K[i]), 1e-2)  # smaller steps meet the Lyapunov solutions' rounding
        up, down = K.copy(), K.copy()
        up[i] += h
        down[i] -= h
        fd = (linear.stationary_cost(model, up) - linear.stationary_cost(model, down)) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=3e-3)


@pytest.mark.parametrize("w_rate", [0.0, 20.0])
def test_the_policy_gradient_is_the_finite_difference_of_the_critics_value_with_the_states_held(w_rate):
    """policy_gradient against a direct reading of its definition: with the states X held at
    their stationary law S under K and the critic Q_K exact, E Q_K(X, K' C X) = tr(Q_K' S)
    + gamma tr(P (A + B K' C) S (A + B K' C)') + gamma tr(P G G'), differenced in K' at K. At
    gamma = 1 it is the exact gradient of the stationary cost."""
    from scipy import linalg as sla

    p, model, K = _fitted_pd(w_omega=0.045, w_tau=0.123, w_rate=w_rate, observe_efference=True)
    K = K + np.r_[0.0, 0.0, np.linspace(-0.01, 0.01, K.size - 2)]
    _, exact = linear.cost_and_gradient(model, K)
    assert np.allclose(linear.policy_gradient(model, K, 1.0), exact, rtol=1e-9, atol=1e-12 * np.abs(exact).max())
    gamma = 0.98
    A_K = model.A + model.B @ K.reshape(1, -1) @ model.C
    S = sla.solve_discrete_lyapunov(A_K, model.G @ model.G.T)
    KC = K.reshape(1, -1) @ model.C
    Q_K = model.Q + KC.T @ model.R @ KC + model.N @ KC + (model.N @ KC).T
    P = sla.solve_discrete_lyapunov(np.sqrt(gamma) * A_K.T, Q_K)

    def value(K2):  # E Q_K(X, K2 C X), X ~ N(0, S)
        K2C = K2.reshape(1, -1) @ model.C
        cost = model.Q + K2C.T @ model.R @ K2C + model.N @ K2C + (model.N @ K2C).T
        A2 = model.A + model.B @ K2C
        return np.trace(cost @ S) + gamma * np.trace(P @ A2 @ S @ A2.T)

    g = linear.policy_gradient(model, K, gamma)
    for i in (0, 1, 5, K.size - 1):
        h = 1e-4 * max(abs(K[i]), 1e-2)
        up, down = K.copy(), K.copy()
        up[i] += h
        down[i] -= h
        assert g[i] == pytest.approx((value(up) - value(down)) / (2 * h), rel=1e-5)
    assert not np.allclose(g, exact, rtol=1e-2)  # discounting changes it


def test_an_exact_critic_descends_to_the_best_static_policy_at_gamma_1():
    """exact_critic_policy at gamma 1 follows the exact gradient of the stationary cost. From the
    fitted PD its entries that start at zero stay zero, so it finds the best PD; with every
    entry nonzero it comes within 5% of the best static policy that BFGS finds; from that policy
    it goes no higher (the flow finds the flat valley's floor a little lower). Discounted, it stops where its own policy
    gradient vanishes, above the undiscounted floor."""
    p, model, K = _fitted_pd(w_omega=0.045, w_tau=0.123, observe_efference=True)
    best = linear.best_static_policy(p)
    assert linear.stationary_cost(model, K) > 3 * best.cost
    pd = linear.exact_critic_policy(model, K, 1.0, tol=1e-6, max_iterations=5000)  # kp and kd only
    assert np.all(pd.K.ravel()[2:] == 0)
    assert pd.cost == pytest.approx(linear.best_pd_policy(p).cost, rel=0.01)
    full = linear.exact_critic_policy(model, K + np.r_[0.0, 0.0, np.full(K.size - 2, -0.01)], 1.0, tol=1e-6,
                                      max_iterations=5000)
    assert full.cost == pytest.approx(best.cost, rel=0.05)
    stop = linear.exact_critic_policy(model, best.K, 1.0)
    assert 0.99 * best.cost <= stop.cost <= best.cost * (1 + 1e-9)
    discounted = linear.exact_critic_policy(model, best.K, 0.98)
    g = linear.policy_gradient(model, discounted.K, 0.98)
    assert np.linalg.norm(g * np.abs(best.K)) / best.cost < 1e-3 and discounted.cost > best.cost


@pytest.mark.parametrize("steps", [None, 6000])
def test_the_best_policies_are_ordered_and_the_best_static_one_is_a_local_optimum(steps):
    """best static linear policy <= best PD <= the fitted PD, on the default's objective, for quiet
    standing (stationary) and over runs of 60 s from the reset; over the runs (the floor that is
    reported) the search converges and no small change of its policy lowers the cost. For quiet
    standing the search runs towards the stability boundary (a near-integrator over the efference
    copy) and is only checked to be below the PDs."""
    p, model, fitted = _fitted_pd(w_omega=0.045, w_tau=0.123, observe_efference=True)
    initial = None if steps is None else linear.reset_covariance(p)

    def cost(K):
        return linear.stationary_cost(model, K) if steps is None else linear.episode_cost(model, K, steps, initial)

    pd_only = np.zeros(fitted.size, dtype=bool)
    pd_only[:2] = True
    best_pd = linear.best_linear_policy(model, fitted, free=pd_only, steps=steps, initial=initial)
    best = linear.best_linear_policy(model, best_pd.K, steps=steps, initial=initial)
    assert best.cost <= best_pd.cost <= cost(fitted)
    assert best.cost < best_pd.cost  # the efference copy is worth something
    if steps is None:
        return
    assert best.gradient_norm < 1e-2
    rng = np.random.default_rng(0)
    for _ in range(20):  # the valley's flattest directions leave the stopping point 1e-7 above its floor
        nudged = best.K * (1 + 1e-3 * rng.standard_normal(best.K.size))
        assert cost(nudged) >= best.cost * (1 - 1e-6)


@pytest.mark.parametrize("w_rate", [0.0, 20.0])
def test_lqg_is_below_the_best_static_policy_and_above_full_knowledge(w_rate):
    """On the default's objective (and with a cost on the command's change): LQR on the true state
    <= LQG <= the best static linear policy of the observation; the filter's measurement floor
    moves LQG's cost by under 2% (0.6% and 1.0% from 1e-9 to 1e-12)."""
    p, model, fitted = _fitted_pd(w_omega=0.045, w_tau=0.123, w_rate=w_rate, observe_efference=True)
    best = linear.best_linear_policy(model, fitted)
    control = linear.lqg(model)
    assert control.lqr_cost < control.cost < best.cost
    assert linear.lqg(model, measurement_floor=1e-12).cost == pytest.approx(control.cost, rel=0.02)
    # The LQG controller as the loop it is: the Kalman gain makes the estimate's error contract.
    n = model.A.shape[0]
    error = (np.eye(n) - control.M @ model.C) @ model.A
    assert np.max(np.abs(np.linalg.eigvals(error))) < 1.0


def test_with_the_whole_state_seen_without_delay_or_noise_lqg_is_lqr():
    p = pc.make_params(preset="thesis", observe_torque=True, w_tau=0.1)  # y = (theta, omega, tau_prev): all of X
    model = linear.linearise(p)
    assert model.observation == ("y_theta", "y_omega", "tau_prev") and len(model.names) == 3
    control = linear.lqg(model)
    assert control.cost == pytest.approx(control.lqr_cost, rel=1e-6)
    # ... and LQR is then the best static policy of y, which finds it from the PD.
    mgl = p.mass * p.gravity * p.length
    best = linear.best_linear_policy(model, linear.pd_policy(model, p, 1.5 * mgl, 0.5 * mgl))
    assert best.cost == pytest.approx(control.lqr_cost, rel=1e-4)
    np.testing.assert_allclose(best.K, -control.L[0], rtol=1e-3)


def test_the_floors_study_sets_each_controller_against_the_floor_of_its_runs(tmp_path):
    """study floors on a short protocol: every row's simulated cost is the mean over the protocol's
    runs of that controller (the classical reference re-simulated here), the ratios are over the
    best static policy of those runs, and the ordering of the floors holds."""
    from pendulum_core.experiments import protocol
    from pendulum_core.studies import floors

    config = {"env": pc.params_to_dict(pc.make_params(preset="young_adult", w_omega=0.045, w_tau=0.123)),
              "train": {"reference_kp": 1.126, "reference_kd": 0.4467}}
    spec = protocol.Protocol(runs=2, seconds=20.0)
    result = floors.floors(config, spec, log=lambda _: None)
    p = pc.params_from_dict(config["env"])
    assert result["floor"] == pytest.approx(linear.best_static_policy(p, steps=2000).cost, rel=1e-9)
    rows = result["rows"]
    classical = pc.ClassicalController.relative(p, 1.126, 0.4467)
    runs = [pc.simulate(p, policy=classical, duration=20.0, seed=s) for s in spec.seeds]
    assert rows["classical reference"]["cost"] == pytest.approx(np.mean(np.concatenate([-t.reward for t in runs])),
                                                                rel=1e-12)
    for row in rows.values():
        if "cost" in row:
            assert row["cost_vs_best_static"] == pytest.approx(row["cost"] / result["floor"], rel=1e-12)
    stationary = [rows[k]["stationary"] for k in ("LQR on the true state (not realisable)", "LQG",
                                                  "best static linear policy", "best PD", "classical reference")]
    assert stationary[:2] == sorted(stationary[:2]) and stationary[1] < result["stationary_floor"] <= stationary[2]
    assert rows["best PD"]["analytic"] >= result["floor"] and rows["classical reference"]["analytic"] >= result["floor"]
    exact = rows["an exact critic's stop at gamma 0.98, from the best static linear policy"]
    assert exact["analytic"] >= result["floor"] * (1 - 1e-6)  # a static policy too: at or above the floor
    with pytest.raises(ValueError, match="no torque cost"):
        floors.floors({"env": {}}, spec)
    assert floors.main(["--config", str(pathlib.Path(__file__).parents[2] / "configs" / "default.json"),
                        "--seeds", "1", "--seconds", "10", "--out", str(tmp_path)]) == 0
    assert "| LQG |" in (tmp_path / "report.md").read_text() and (tmp_path / "floors.json").exists()


def test_an_observation_history_is_the_past_observations_and_lowers_the_floor_towards_lqg():
    """with_observation_history: the appended entries are y[k - lag] exactly, stepping the
    extended system; the best static policy of the longer observation is below the memoryless
    one's and not below LQG, the floor of any causal controller."""
    p = pc.make_params(preset="young_adult", w_omega=0.045, w_tau=0.123, w_rate=20.0)
    model = linear.linearise(p)
    initial = linear.reset_covariance(p)
    extended, initial_x = linear.with_observation_history(model, initial, (5, 10))
    assert len(extended.observation) == 3 * len(model.observation)
    assert extended.observation[-1] == "y_omega[-10]"
    rng = np.random.default_rng(1)
    mgl = p.mass * p.gravity * p.length
    K = linear.pd_policy(model, p, 1.2 * mgl, 0.4 * mgl)
    x, xe = np.zeros(model.A.shape[0]), np.zeros(extended.A.shape[0])
    seen = []
    for k in range(40):
        w = rng.standard_normal(model.G.shape[1])
        y, ye = model.C @ x, extended.C @ xe
        np.testing.assert_allclose(ye[:y.size], y, atol=1e-15)
        seen.append(y)
        for j, lag in enumerate((5, 10)):
            if k >= lag:
                np.testing.assert_allclose(ye[(j + 1) * y.size:(j + 2) * y.size], seen[k - lag], atol=1e-15)
        a = float(K @ y)
        x = model.A @ x + model.B[:, 0] * a + model.G @ w
        xe = extended.A @ xe + extended.B[:, 0] * a + extended.G @ w
    assert np.allclose(initial_x[:initial.shape[0], :initial.shape[0]], initial)
    memoryless = linear.best_static_policy(p)
    K0 = np.concatenate([memoryless.K, np.zeros(len(extended.observation) - memoryless.K.size)])
    assert linear.stationary_cost(extended, K0) == pytest.approx(memoryless.cost, rel=1e-9)
    with_memory = linear.best_linear_policy(extended, K0)
    assert linear.lqg(model).cost * (1 - 0.02) <= with_memory.cost < memoryless.cost
    with pytest.raises(ValueError, match="lags must be >= 1"):
        linear.with_observation_history(model, initial, (0,))


def test_policies_near_the_floor_cost_their_ratio_in_the_linear_model_and_in_simulation():
    """study floors --near-floor: each perturbed policy's linearised cost over the runs is the
    asked ratio of the floor's (bisection), and simulated under the protocol it costs about that
    ratio too (the same runs for every policy, so the noise is shared)."""
    from pendulum_core.experiments import protocol
    from pendulum_core.studies import floors

    p = pc.make_params(preset="young_adult", w_omega=0.045, w_tau=0.123)
    spec = protocol.Protocol(runs=3, seconds=30.0)
    steps = 3000
    model, initial = linear.linearise(p), linear.reset_covariance(p)
    K = np.atleast_2d(linear.best_static_policy(p, steps=steps).K)
    d = np.random.default_rng(1).normal(size=K.shape) * np.abs(K)
    K2 = floors.policy_at_ratio(model, K, d, 1.25, steps, initial)
    assert linear.episode_cost(model, K2, steps, initial) == pytest.approx(
        1.25 * linear.episode_cost(model, K, steps, initial), rel=1e-6)
    result = floors.near_floor({"env": pc.params_to_dict(p)}, spec, ratios=(1.1, 1.5), directions=3, log=lambda _: None)
    for ratio, row in result["ratios"].items():
        lo, hi = row["simulated_ratio"]
        assert 0.85 * float(ratio) < lo <= hi < 1.15 * float(ratio), (ratio, lo, hi)
        assert row["stood"] == 3
        for m in floors.MEASURES:
            assert row[m][0] <= row[m][1]
    assert result["ratios"]["1.5"]["ap_rms_mm"][1] > result["floor"]["ap_rms_mm"]  # a worse policy sways more
    # The curvature predicts the cost of a small move: J(K + s d) / J(K) - 1 = s^2 d'H d / 2 (d relative).
    H = floors.relative_curvature(model, K, steps, initial)
    u = np.random.default_rng(2).normal(size=K.size)
    K3 = floors.policy_at_ratio(model, K, (u * np.abs(K.ravel())).reshape(K.shape), 1.001, steps, initial)
    s = np.max(np.abs((K3 - K).ravel() / (u * np.abs(K.ravel()))))
    assert 0.5 * s * s * u @ H @ u == pytest.approx(0.001, rel=0.05)
    assert np.all(np.linalg.eigvalsh(H) > 0)  # the floor is a minimum
    assert result["curvature"] == pytest.approx(list(np.linalg.eigvalsh(H)), rel=1e-9)
    text = "\n".join(floors.near_floor_markdown(result, spec))
    assert "| 1.5 |" in text and "(the floor)" in text
    assert floors.main(["--near-floor", "1", "--near-floor-ratios", "1.1,0.9"]) == 2  # a ratio below the floor


def test_a_policys_gain_at_upright_and_each_axis_loop_against_the_whole_closed_loop():
    """policy_gain recovers a linear policy's matrix and an odd tanh network's first-order gain;
    axis_spectral_radii splits the block-diagonal closed loop by axis (its largest radius is the
    whole loop's, from numpy's eigenvalues), and a destabilising ML gain shows on ML alone."""
    rng = np.random.default_rng(0)
    W = rng.standard_normal((2, 5))
    np.testing.assert_allclose(linear.policy_gain(lambda y: W @ y, 5), W, atol=1e-9)
    np.testing.assert_allclose(linear.policy_gain(lambda y: np.tanh(W @ y), 5), W, atol=1e-6)
    p = pc.make_params(preset="young_adult_2d")
    model = linear.linearise(p)
    gains = preset_controller("young_adult_2d")
    mgh = p.mass * p.gravity * p.length
    K = linear.pd_policy(model, p, [gains["kp"] * mgh, gains["kp_ml"] * mgh], [gains["kd"] * mgh, gains["kd_ml"] * mgh])
    radii = linear.axis_spectral_radii(p, K)
    whole = np.max(np.abs(np.linalg.eigvals(model.A + model.B @ K @ model.C)))
    assert len(radii) == 2 and max(radii) == pytest.approx(whole, rel=1e-9) and max(radii) < 1
    pushed = linear.pd_policy(model, p, [gains["kp"] * mgh, -3.0 * mgh], [gains["kd"] * mgh, gains["kd_ml"] * mgh])
    ap, ml = linear.axis_spectral_radii(p, pushed)
    assert ap == pytest.approx(radii[0], rel=1e-12) and ml > 1  # ML torque with the lean: ML grows, AP as before
    assert linear.stationary_cost(model, pushed) == float("inf")


def test_a_rigid_axis_that_stands_passively_still_gets_a_floor():
    """parkinson's ML axis (passive stiffness 2.3 m g h) is pushed over through its delay by every
    large starting PD of the floor's search; the search's small ones (down to no gain) still give
    it a floor, at or below the zero command's cost."""
    p = pc.make_params(preset="parkinson", w_omega=0.045, w_tau=0.123, observe_efference=True)
    ml = linear.axis_params(p)[1]
    assert ml.stiffness > ml.mass * ml.gravity * ml.length  # stands with no command at all
    model = linear.linearise(ml)
    mgl = ml.mass * ml.gravity * ml.length
    assert all(not np.isfinite(linear.stationary_cost(model, linear.pd_policy(model, ml, kp * mgl, kd * mgl)))
               for kp, kd in linear._START_GAINS[:6])
    best = linear.best_static_policy(ml)
    assert np.isfinite(best.cost) and best.cost <= linear.stationary_cost(model, np.zeros(len(model.observation)))
    assert np.isfinite(linear.best_static_policy(p, steps=6000).cost)
