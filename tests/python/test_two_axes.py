"""The two-axis model: the ML axis off is the one-axis model bit for bit;
on, it follows the numpy reference; its outputs, controller, Gymnasium env, the dataset's
two-axis measures, the population comparison and the statokinesigram."""

import json
import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.analysis import distance as dist
from pendulum_core.analysis import plots
from pendulum_core.analysis import population as two_axes
from pendulum_core.analysis.data import hbedb_trial_files, load_hbedb_metadata, load_hbedb_trial
from pendulum_core.analysis.reference import builtin_reference
from pendulum_core.model.params import CONTROLLER_GAINS
from pendulum_core.model.simulation import COLUMNS, ML_COLUMNS, Trajectory
from pendulum_core.experiments import protocol

from reference_model import two_axis_rollout

ML_VALUES = dict(ml_damping=3.0, ml_stiffness=400.0, ml_tau_max=90.0, ml_noise_amplitude=0.4,
                 ml_slow_disturbance=0.6, ml_slow_time_constant=4.0, ml_sensory_noise_theta=3e-4,
                 ml_sensory_noise_omega=2e-3, ml_theta_max=0.3, ml_theta0_max=0.03, ml_omega0_max=0.02)
FEEDBACK = dict(sensory_delay=0.1, sensory_noise_theta=2e-4, sensory_noise_omega=1e-3, slow_disturbance=0.8,
                muscle_time_constant=0.04, noise_amplitude=0.3, stiffness=140.0, observe_efference=True,
                tremor_amplitude=0.4)


ML_SIGNALS = {name for name, _, _, axis in pc._core.signal_fields() if axis == 1}


def _columns(tr):
    return {name: getattr(tr, name) for name, *_ in COLUMNS if name not in ML_COLUMNS}


@pytest.mark.parametrize("preset", ["thesis", "young_adult"])
def test_ml_axis_off_reproduces_the_one_axis_model_bit_for_bit(preset):
    one = pc.make_params(preset=preset)
    off = pc.make_params(preset=preset, ml_axis=False, **ML_VALUES)
    assert off.observation_dim == one.observation_dim and off.noise_dim == one.noise_dim and off.action_dim == 1
    for seed in (0, 4):
        a = pc.simulate(one, duration=30, seed=seed)
        b = pc.simulate(off, duration=30, seed=seed)
        for name, column in _columns(a).items():
            assert np.array_equal(column, getattr(b, name)), name  # exact
        assert all(getattr(b, name) is None for name in ML_COLUMNS)
    ea, eb = pc.Environment(one, seed=2), pc.Environment(off, seed=2)
    ba, bb = pc.BatchEnvironment(one, num_envs=8, seed=5), pc.BatchEnvironment(off, num_envs=8, seed=5)
    for k in range(600):
        act = 0.01 * np.sin(0.05 * k)
        ra, rb = ea.step(act), eb.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1:4] == rb[1:4] and ra[4] == rb[4]
        xa, xb = ba.step(np.full(8, act)), bb.step(np.full(8, act))
        for u, v in zip(xa[:4], xb[:4]):
            assert np.array_equal(u, v)
        assert xa[4].keys() == xb[4].keys() and not any(key in ML_SIGNALS for key in xb[4])
        for key in xa[4]:
            assert np.array_equal(xa[4][key], xb[4][key]), key


@pytest.mark.parametrize("foam", [{}, {"on_foam": True, "foam_noise_theta": 3e-4, "foam_noise_omega": 2e-3,
                                        "ml_foam_noise_theta": 5e-4, "ml_foam_noise_omega": 1e-3}])
def test_ml_axis_follows_the_numpy_reference(foam):
    # Passive stiffness above m g l on both axes, so that the open-loop run stands.
    p = pc.make_params(**{**FEEDBACK, "stiffness": 900.0}, **{**ML_VALUES, "ml_stiffness": 1100.0}, ml_axis=True,
                       **foam)
    n = 1200
    rng = np.random.default_rng(3)
    xi = rng.standard_normal((n, p.noise_dim))
    actions = np.column_stack([0.002 * np.sin(0.013 * np.arange(n)), 0.05 * np.sin(0.021 * np.arange(n))])
    env = pc.Environment(p, seed=0)
    env.state = env.state_at(0.01, -0.02)  # AP there, ML upright at rest; no disturbance or noise drawn yet
    obs, info = [env.observation()], []
    for k in range(n):
        o, _, terminated, _, i = env.step(actions[k], xi=xi[k])
        obs.append(o)
        info.append(i)
        assert not terminated
    ap, ml = two_axis_rollout(p, 0.01, -0.02, actions, xi)
    for key in ("tau_nc", "tau", "disturbance", "cop", "com"):
        np.testing.assert_allclose([i[key] for i in info], ap[key], rtol=0, atol=1e-11, err_msg=key)
        np.testing.assert_allclose([i[key + "_ml"] for i in info], ml[key], rtol=0, atol=1e-11, err_msg=key + "_ml")
    seen = np.array(obs[:-1])
    k = p.axis_observation_dim
    np.testing.assert_allclose(seen[:, :k], ap["seen"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(seen[:, k:], ml["seen"], rtol=0, atol=1e-12)
    assert np.abs(ml["theta"]).max() > 1e-3  # the ML axis moved


def test_python_spells_per_axis_names_by_the_cores_rule():
    """Columns and signals append the axis ("cop_ml"); Params fields and preset gains put it in
    front or behind as the config spells them; the AP axis's name is the plain one."""
    ml = [name for name, _, _, axis in COLUMNS if axis == 1]
    assert "cop_ml" in ml and ml == [pc._core.axis_name(name[: -len("_ml")], 1) for name in ml]
    assert all(pc._core.axis_name(name, 0) == name for name, _, _, axis in COLUMNS if axis == 0)
    fields = {name for name, _ in pc._core.param_fields()}
    assert {pc._core.axis_field_name(n[len("ml_"):], 1) for n in fields if n.startswith("ml_") and n != "ml_axis"} \
        <= fields and pc._core.axis_field_name("stiffness", 1) == "ml_stiffness"
    assert CONTROLLER_GAINS == ("kp", "kd", "ki", "kp_ml", "kd_ml", "ki_ml")
    with pytest.raises(ValueError, match="axis"):
        pc._core.axis_name("cop", pc._core.MAX_AXES)


def test_two_axis_simulate_controls_both_axes_and_falls_on_either():
    p = pc.make_params(preset="young_adult", ml_axis=True, ml_stiffness=140.0, ml_slow_disturbance=0.8)
    ctl = pc.ClassicalController.relative(p, 1.549, 0.5254, 0.0, 1.6, 0.35)
    tr = pc.simulate(p, policy=ctl, duration=30, seed=1)
    assert not tr.terminated and tr.cop_ml.shape == tr.cop.shape and np.std(tr.cop_ml) > 1e-4
    assert tr.on_axis("cop", 1) is tr.cop_ml and tr.on_axis("theta", 0) is tr.theta
    assert pc.simulate(pc.make_params(), duration=1).on_axis("cop", 1) is None  # a one-axis model's
    # The ML torque is the ML law on the ML observation (no delay line reached yet at step 0: the reset state).
    kp_ml, kd_ml, _ = ctl.gains[1]
    np.testing.assert_allclose(tr.tau_nc_ml[0], -(kp_ml * tr.theta_ml[0] + kd_ml * tr.omega_ml[0]),
                               rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="2 axes"):
        pc.simulate(p, policy=pc.ClassicalController.relative(p, 1.5, 0.5), duration=1)
    weak = pc.ClassicalController.relative(p, 1.549, 0.5254, 0.0, 0.5, 0.1)  # below gravity in ML only
    fall = pc.simulate(p, policy=weak, duration=30, seed=1)
    assert fall.terminated and np.abs(fall.theta_ml[-1]) > p.ml_theta_max * 0.9
    assert np.abs(fall.theta).max() < p.theta_max


def test_open_loop_two_axis_actions_and_their_shape():
    p = pc.make_params(ml_axis=True)
    tr = pc.simulate(p, actions=np.zeros((50, 2)), seed=0)
    assert tr.action_ml.shape == (50,)
    with pytest.raises(ValueError, match="shape"):
        pc.simulate(p, actions=np.zeros(50), seed=0)


def test_gymnasium_two_axis_env():
    import gymnasium
    env = gymnasium.make(pc.model.gym_env.ENV_ID, preset="young_adult", ml_axis=True)
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (2,) and obs.shape == (2 * env.unwrapped.params.axis_observation_dim,)
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 0.01], dtype=np.float32))
    assert "cop_ml" in info and "com_ml" in info
    with pytest.raises(ValueError):
        env.step(np.array([0.0], dtype=np.float32))
    vec = gymnasium.make_vec(pc.model.gym_env.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", ml_axis=True)
    vec.reset(seed=1)
    _, _, _, _, info = vec.step(np.zeros((3, 2)))
    assert info["cop_ml"].shape == (3,)


def test_ml_profile_measures_the_ml_cop():
    p = pc.make_params(preset="young_adult", ml_axis=True)
    ctl = pc.ClassicalController.relative(p, 1.549, 0.5254, 0.0, 1.6, 0.35)
    tr = pc.simulate(p, policy=ctl, duration=40, seed=2)
    ml = protocol.run_profile(tr, axis="ml")
    x = protocol.cop_mm(tr, "ml")
    assert ml.values["ap_rms_mm"] == pytest.approx(np.std(x), rel=1e-12)
    assert ml.values["ap_rms_mm"] != pytest.approx(protocol.run_profile(tr).values["ap_rms_mm"])
    with pytest.raises(ValueError):
        protocol.run_profile(pc.simulate(pc.make_params(), duration=10), axis="ml")


def _as_trajectory(trial):
    """A recording dressed as a two-axis model run (COP in m), to run it through the model's path."""
    n = trial.ap_mm.size
    zeros = np.zeros(n)
    cols = {name: zeros for name, *_ in COLUMNS}
    cols.update(cop=trial.ap_mm * 1e-3, cop_ml=trial.ml_mm * 1e-3, t=np.arange(n) / trial.fs_hz)
    return Trajectory(terminated=False, dt=1.0 / trial.fs_hz, **cols)


def test_the_models_two_axis_measures_are_the_datasets_own_values(shared_data):
    table = load_hbedb_metadata(shared_data / "hbedb" / "trials.csv")
    for path in hbedb_trial_files(shared_data)[::7]:
        trial = load_hbedb_trial(path, table)
        i = np.flatnonzero(table.trial == trial.name)[0]
        ours = protocol.two_axis_measures(_as_trajectory(trial), t_skip_s=0.0, lowpass_hz=None)
        assert ours["ellipse_area_mm2"] == pytest.approx(table.cop_area_cm2[i] * 100, rel=1e-9), trial.name
        assert ours["resultant_velocity_mm_s"] == pytest.approx(table.cop_velocity_cm_s[i] * 10, rel=1e-9)
        assert ours["mean_frequency_hz"] == pytest.approx(table.cop_mean_frequency_hz[i], rel=1e-9)
        assert ours["ml_rms_mm"] == pytest.approx(np.std(trial.ml_mm), rel=1e-12)


def test_population_ranges_and_the_comparison(shared_data):
    table = load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt")
    ranges = two_axes.population_ranges(table, "Young")
    builtin = builtin_reference("Young")
    for name, r in ranges.items():
        assert r.n_subjects == 87
        assert (r.p5, r.p50, r.p95) == pytest.approx(
            (builtin.ranges[name].p5, builtin.ranges[name].p50, builtin.ranges[name].p95), rel=1e-12)
    p = pc.make_params(preset="young_adult", ml_axis=True)
    ctl = pc.ClassicalController.relative(p, 1.549, 0.5254, 0.0, 1.6, 0.35)
    runs = [pc.simulate(p, policy=ctl, duration=65, seed=s) for s in (1, 2, 3)]
    c = two_axes.compare_population([protocol.two_axis_measures(r) for r in runs], table)
    assert c.runs == 3 and [r.name for r in c.rows] == ["resultant_velocity_mm_s", "ellipse_area_mm2",
                                                         "mean_frequency_hz"]
    for row in c.rows:
        v = [r[row.name] for r in c.per_run]
        assert row.model_median == pytest.approx(np.median(v)) and row.model_min <= row.model_median <= row.model_max
        assert row.within == (row.reference.p5 <= row.model_median <= row.reference.p95)
    with pytest.raises(ValueError):
        protocol.two_axis_measures(pc.simulate(pc.make_params(), duration=10))


def test_statokinesigram_is_a_figure_of_two_panels():
    rng = np.random.default_rng(0)
    fig = plots.statokinesigram(rng.normal(size=500), rng.normal(size=500), rng.normal(size=400),
                                rng.normal(size=400), human_label="BDS00001")
    assert len(fig.axes) == 2 and fig.axes[0].get_xlabel() == "ML COP (mm)"


def test_the_one_axis_default_is_the_two_axis_young_adults_ap_axis():
    """young_adult (configs/default.json) takes young_adult_2d's AP axis, which was fitted with the
    population table: every AP parameter, the AP gains and the fitted AP values' intervals are the
    same."""
    from pendulum_core.model.params import preset_path

    one, two = (json.loads(preset_path(name).read_text()) for name in ("young_adult", "young_adult_2d"))
    p1, p2 = pc.make_params(preset="young_adult"), pc.make_params(preset="young_adult_2d")
    ap_fields = [n for n in pc.param_names() if not n.startswith("ml_") and n != "ml_axis"]
    assert {n: getattr(p1, n) for n in ap_fields} == {n: getattr(p2, n) for n in ap_fields}
    assert (one["controller"]["kp"], one["controller"]["kd"]) == (two["controller"]["kp"], two["controller"]["kd"])
    fitted_ap = [n for n in two["intervals"] if not n.startswith("ml_") and not n.endswith("_ml")]
    assert set(fitted_ap) >= {"noise_amplitude", "sensory_delay", "slow_disturbance", "slow_time_constant", "kp", "kd"}
    for name in fitted_ap:
        assert one["intervals"][name] == two["intervals"][name], name
