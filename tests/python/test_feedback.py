"""Sensory delay and noise, slow disturbance, muscle time constant, efference copy and the
classical controller, from Python: the C++ fast path against the numpy reference, presets."""

import json
import pathlib

import gymnasium
import numpy as np
import pytest

import pendulum_core as pc
from reference_model import rk4_rollout

ROOT = pathlib.Path(__file__).resolve().parents[2]

FEEDBACK = dict(sensory_delay=0.15, sensory_noise_theta=3e-4, sensory_noise_omega=2e-3, slow_disturbance=0.4,
                slow_time_constant=2.0, muscle_time_constant=0.1, noise_amplitude=2.0, w_tau=0.2)


def numpy_classical(kp, kd, ki, p):
    integral = [0.0]

    def policy(y, k):
        if ki == 0:
            return (-kp * y[0] - kd * y[1]) / p.tau_max
        integral[0] += y[0] * p.dt
        return (-kp * y[0] - kd * y[1] - ki * integral[0]) / p.tau_max
    return policy


VISION = {"visual_noise_theta": 2e-4, "visual_noise_omega": 5e-3}
FOAM = {"on_foam": True, "foam_noise_theta": 4e-4, "foam_noise_omega": 3e-3}
TREMOR = {"tremor_amplitude": 1.5, "tremor_frequency": 5.3}


@pytest.mark.parametrize("extra", [{}, {"observe_efference": True, "observe_torque": True},
                                   {"sensory_noise_theta": 0.0, "slow_disturbance": 0.0},
                                   VISION, {**VISION, "eyes_closed": True, "sensory_noise_time_constant": 0.7},
                                   {**VISION, "eyes_closed": True, "eyes_closed_weight_theta": 0.97,
                                    "eyes_closed_weight_omega": 0.95},  # a weaker loop that still stands
                                   {**VISION, "eyes_closed_weight_omega": 0.7},  # eyes open: no effect
                                   TREMOR,
                                   {**TREMOR, "slow_disturbance": 0.0},
                                   {"muscle_order": 2, "muscle_time_constant": 0.04, "sensory_delay": 0.08},  # the twitch
                                   {"w_rate": 50.0},  # the reward's cost on the command's change
                                   {**VISION, "visual_extra_delay": 0.05, "sensory_delay": 0.08},  # vision 5 steps later
                                   {**VISION, "visual_extra_delay": 0.07, "sensory_delay": 0.0,
                                    "muscle_order": 2, "muscle_time_constant": 0.05},
                                   FOAM,  # the foam's noise added in variance, no vision
                                   {**FOAM, **VISION, "sensory_noise_time_constant": 0.7},  # fused with vision
                                   {**FOAM, **VISION, "eyes_closed": True},
                                   {**FOAM, **VISION, "visual_extra_delay": 0.05, "sensory_delay": 0.08},
                                   {**FOAM, "sensory_noise_theta": 0.0, "sensory_noise_omega": 0.0},  # foam's alone
                                   {**FOAM, "on_foam": False}])  # off the foam: no effect
def test_classical_closed_loop_matches_the_numpy_reference(extra):
    p = pc.make_params(**{**FEEDBACK, **extra})
    n = 1500
    rng = np.random.default_rng(5)
    xi = rng.standard_normal((n, p.noise_dim))
    ctl = pc.ClassicalController.relative(p, 1.2, 0.35, 0.1)
    tr = pc.simulate(p, policy=ctl, n_steps=n, seed=3, xi=xi, theta0=0.02, omega0=-0.01, stop_on_fall=False)
    drawn = pc.Environment(p, seed=3).state  # the reset's own draws of z and the first sensory noise
    ref = rk4_rollout(p, 0.02, -0.01, xi=xi, policy=numpy_classical(ctl.kp, ctl.kd, ctl.ki, p), n=n,
                      z0=drawn.disturbance, eta0=(drawn.eta_theta, drawn.eta_omega), phi0=drawn.tremor_phase)
    for name in (n for n, *_ in pc.model.simulation.COLUMNS if n not in pc.model.simulation.ML_COLUMNS):
        if name != "t":
            np.testing.assert_allclose(getattr(tr, name), ref[name], rtol=0, atol=1e-11, err_msg=name)
    assert np.abs(tr.theta).max() > 1e-3 and not tr.terminated


def assert_seen_as_the_reference(p, xi_seed: int, n: int = 300):
    """The environment's observations under open-loop actions equal the numpy reference's."""
    env = pc.Environment(p, seed=8)
    s = env.state
    xi = np.random.default_rng(xi_seed).standard_normal((n, p.noise_dim))
    actions = 0.03 * np.sin(np.arange(n) * 0.1)
    ref = rk4_rollout(p, s.theta, s.omega, actions, xi, z0=s.disturbance, eta0=(s.eta_theta, s.eta_omega))
    seen = [env.observation()]
    for k in range(n - 1):
        seen.append(env.step(actions[k], xi=xi[k])[0])
    np.testing.assert_allclose(np.array(seen), ref["seen"][:n], rtol=0, atol=1e-12)


def test_the_environment_sees_what_the_reference_sees():
    p = pc.make_params(**FEEDBACK, observe_efference=True)
    assert p.observation_dim == 2 + 15
    assert_seen_as_the_reference(p, 0)


def test_late_vision_is_seen_at_its_own_delay():
    """The efference copy still covers the other channel's delay; vision's later lean enters the
    fused estimate with its inverse-variance weight (checked by the reference), and with the eyes
    closed, or no visual channel, a visual delay changes nothing at all."""
    p = pc.make_params(**FEEDBACK, **VISION, observe_efference=True, visual_extra_delay=0.05)
    assert p.observation_dim == 2 + 15
    assert_seen_as_the_reference(p, 1)
    for off in ({"eyes_closed": True}, {"visual_noise_theta": 0.0, "visual_noise_omega": 0.0}):
        now = pc.simulate(pc.make_params(**{**FEEDBACK, **VISION, **off}), n_steps=500, seed=4)
        late = pc.simulate(pc.make_params(**{**FEEDBACK, **VISION, **off, "visual_extra_delay": 0.1}), n_steps=500,
                           seed=4)
        np.testing.assert_array_equal(now.cop, late.cop)


def test_noise_shapes_are_checked():
    p = pc.make_params(**FEEDBACK)
    assert p.noise_dim == 4
    with pytest.raises(ValueError, match=r"xi must have shape \(10, 4\)"):
        pc.simulate(p, n_steps=10, xi=np.zeros(10))
    env = pc.Environment(p)
    with pytest.raises(ValueError, match=r"xi must have shape \(4,\)"):
        env.step(0.0, xi=0.5)
    with pytest.raises(ValueError, match="delay"):
        env.state = pc.State()  # no delay line


def test_presets_are_data_shared_with_the_trainer():
    assert {"thesis", "delayed"} <= set(pc.preset_names())
    thesis = pc.make_params(preset="thesis")
    assert pc.params_to_dict(thesis) == pc.params_to_dict(pc.Params())
    # configs/thesis.json's env section agrees with the preset on every key it sets.
    shipped = json.loads((ROOT / "configs" / "thesis.json").read_text())["env"]
    assert all(pc.load_preset("thesis")[k] == v for k, v in shipped.items())
    delayed = pc.make_params(preset="delayed", sensory_delay=0.12)
    assert delayed.sensory_delay == 0.12 and delayed.muscle_time_constant == 0.1
    assert delayed.effective_filter_factor == pytest.approx(1 - np.exp(-0.1))
    with pytest.raises(ValueError, match="unknown preset 'thesys'; did you mean 'thesis'"):
        pc.make_params(preset="thesys")


def test_preset_files_are_checked(tmp_path, monkeypatch):
    (tmp_path / "bad.json").write_text(json.dumps({"env": {"filter_facter": 0.3}}))
    (tmp_path / "odd.json").write_text(json.dumps({"env": {}, "agent": {}}))
    monkeypatch.setenv("PENDULUM_PRESETS", str(tmp_path))
    with pytest.raises(ValueError, match=r"bad.json: unknown key 'env.filter_facter'; did you mean 'filter_factor'"):
        pc.make_params(preset="bad")
    with pytest.raises(ValueError, match=r"odd.json: unknown key 'agent'"):
        pc.make_params(preset="odd")
    # A preset's intervals document values it sets, as {low, high, identified}.
    good = {"env": {"stiffness": 80.0}, "controller": {"kp": 1.0},
            "intervals": {"stiffness": {"low": 10.0, "high": 600.0, "identified": False}, "kp": {"low": 0.8, "high": 1.1}}}
    (tmp_path / "good.json").write_text(json.dumps(good))
    assert pc.make_params(preset="good").stiffness == 80.0
    for name, intervals, needle in (
            ("unset", {"damping": {"low": 0, "high": 1}}, "'intervals.damping': the preset sets no such value"),
            ("reversed", {"stiffness": {"low": 2, "high": 1}}, "'intervals.stiffness': must be"),
            ("extra", {"stiffness": {"low": 1, "high": 2, "best": 1.5}}, "unknown key 'best'"),
            ("flag", {"stiffness": {"low": 1, "high": 2, "identified": "yes"}}, "identified: must be true or false")):
        (tmp_path / f"{name}.json").write_text(json.dumps({**good, "intervals": intervals}))
        with pytest.raises(ValueError, match=needle):
            pc.make_params(preset=name)


def test_ranges_are_in_the_table_and_validation_walks_it():
    ranges = pc._core.param_ranges()
    assert set(ranges) == set(pc.param_names())
    assert ranges["filter_factor"] == (0.0, 1.0, True, False)
    with pytest.raises(ValueError, match=r"'sensory_delay' = -0.1: must be in \[0, 2\]"):
        pc.make_params(sensory_delay=-0.1)
    with pytest.raises(ValueError, match="slow_time_constant"):
        pc.make_params(slow_time_constant=0.0)


def test_gym_env_takes_a_preset_and_reports_every_signal():
    env = gymnasium.make("pendulum_core/InvertedPendulumSway-v0", preset="delayed", observe_efference=True)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (2 + 15,)
    obs, reward, terminated, truncated, info = env.step(np.array([0.01], dtype=np.float32))
    assert set(info) == {name for name, _, _, axis in pc._core.signal_fields() if axis == 0}  # no ML axis
    assert info["disturbance"] != 0.0
    assert env.observation_space.contains(obs)
    thesis = gymnasium.make("Inverted_Pendulum-v0")
    assert pc.params_to_dict(thesis.unwrapped.params) == pc.params_to_dict(pc.make_params(preset="thesis"))


def test_tuned_classical_gains_are_a_local_optimum_of_the_evaluation_cost():
    from pendulum_core.model.classical import evaluate, tune_gains
    p = pc.make_params(preset="delayed")
    seeds, seconds = range(1000000, 1000003), 20.0
    tuned = tune_gains(p, seeds=seeds, seconds=seconds)
    assert tuned.cost.survival == 1.0 and 0 < tuned.grid_survived < tuned.grid_size
    assert evaluate(p, tuned.controller(p), seeds=seeds, seconds=seconds) == tuned.cost
    # No worse than the thesis's PD reference gains (if they stand at all) or any nearby gains.
    pd = evaluate(p, pc.pd_reference(p), seeds=seeds, seconds=seconds)
    assert pd.survival < 1 or tuned.cost.mean_cost <= pd.mean_cost
    for dkp, dkd in [(0.03, 0), (-0.03, 0), (0, 0.03), (0, -0.03)]:
        near = evaluate(p, pc.ClassicalController.relative(p, tuned.kp + dkp, tuned.kd + dkd), seeds=seeds,
                        seconds=seconds)
        assert near.survival < 1 or near.mean_cost >= tuned.cost.mean_cost * (1 - 1e-9)


def test_a_placed_or_reset_body_is_seen_where_it_was_put_for_d_steps():
    p = pc.make_params(preset="delayed", observe_efference=True)
    d = p.delay_steps
    env = gymnasium.make("pendulum_core/InvertedPendulumSway-v0", preset="delayed", observe_efference=True)
    obs, _ = env.reset(seed=3, options={"theta0": 0.02, "omega0": 0.0})
    seen = [obs]
    for _ in range(d + 1):
        seen.append(env.step(np.array([0.0], dtype=np.float32))[0])
    assert all(o[0] == 0.02 and o[1] == 0.0 for o in seen[:d + 1])  # the reset state, d + 1 observations
    assert seen[d + 1][0] != 0.02  # then the state one step after it
    tr = pc.simulate(p, policy=pc.ClassicalController.relative(p, 1.36, 0.62), n_steps=d + 2, theta0=0.02, omega0=0.0)
    assert np.all(tr.theta[: d + 2] != 0) and tr.action[0] == tr.action[d]  # it acts on the placed state for d + 1 steps
