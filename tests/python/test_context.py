"""Context policies (domain randomisation with context): the context's normalised inputs, its draws, and the
simulation of a context policy against a hand-built loop that feeds the actor obs + context."""

import json

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.model.context import load_context_policy

FIELDS = [("stiffness", 30.0, 300.0, True), ("damping", 0.5, 10.0, False), ("slow_disturbance", 0.5, 2.5, True)]


def base():
    return pc.make_params(preset="young_adult", observe_efference=True, stiffness=60.0, damping=4.9,
                          slow_disturbance=0.9)


def normalised(values):
    """The numpy reference of the context inputs: [low, high] -> [-1, 1], on the log scale where asked."""
    out = []
    for (_, low, high, log), v in zip(FIELDS, values):
        if log:
            low, high, v = np.log(low), np.log(high), np.log(v)
        out.append(2 * (v - low) / (high - low) - 1)
    return np.array(out)


def test_context_inputs_are_the_normalised_parameters():
    context = pc.Context(FIELDS, base())
    rng = np.random.default_rng(0)
    for _ in range(20):
        values = [rng.uniform(low, high) for _, low, high, _ in FIELDS]
        p = context.apply(base(), values)
        assert context.values(p) == pytest.approx(values, rel=0, abs=0)
        np.testing.assert_allclose(context.inputs(p), normalised(values), rtol=0, atol=1e-14)
    assert context.inputs(base()) == pytest.approx(normalised([60.0, 4.9, 0.9]), abs=1e-14)


def test_context_draws_follow_the_seed_and_the_ranges():
    context = pc.Context(FIELDS, base())
    a, b, c = context.sample(3, 5000), context.sample(3, 5000), context.sample(4, 5000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    for k, (_, low, high, log) in enumerate(FIELDS):
        assert a[:, k].min() >= low and a[:, k].max() <= high
        # uniform on its own scale: the mean of the normalised draw is 0 within 4 standard errors
        u = (np.log(a[:, k]) - np.log(low)) / np.log(high / low) if log else (a[:, k] - low) / (high - low)
        assert abs(u.mean() - 0.5) < 4 * np.sqrt(1 / 12 / len(u))
        assert abs(u.var() - 1 / 12) < 0.01


def test_context_errors_name_the_field():
    with pytest.raises(ValueError, match="'stifness' is not a model field"):
        pc.Context([("stifness", 1.0, 2.0, False)], base())
    with pytest.raises(ValueError, match="efference"):
        pc.Context([("sensory_delay", 0.1, 0.2, False)], base())
    context = pc.Context(FIELDS, base())
    with pytest.raises(ValueError, match="'damping' = 20 lies outside the context range"):
        context.check_inside(pc.make_params(damping=20.0, stiffness=60.0, slow_disturbance=1.0))


def random_actor(obs_dim, k, seed=0):
    rng = np.random.default_rng(seed)
    n = obs_dim + k
    layers = [dict(weight=rng.normal(0, 0.5, (16, n)), bias=rng.normal(0, 0.2, 16), activation="relu"),
              dict(weight=rng.normal(0, 0.05, (1, 16)), bias=rng.normal(0, 0.2, 1), activation="tanh")]
    scale = np.concatenate([[10.0, 2.0], np.full(obs_dim - 2, 10.0), np.ones(k)])
    return layers, scale, pc.Mlp(layers, input_scale=scale, odd=True, mirror_dim=obs_dim)


def numpy_actor(layers, scale, obs_dim, x):
    """(f(s, c) - f(-s, c)) / 2 on the scaled input, in numpy."""
    def f(v):
        h = np.maximum(layers[0]["weight"] @ v + layers[0]["bias"], 0.0)
        return np.tanh(layers[1]["weight"] @ h + layers[1]["bias"])[0]
    v = np.asarray(x) * scale
    m = v.copy()
    m[:obs_dim] *= -1
    return 0.5 * (f(v) - f(m))


def test_context_simulation_equals_a_hand_built_loop():
    context = pc.Context(FIELDS, base())
    p = context.apply(base(), [120.0, 2.0, 1.5])
    layers, scale, mlp = random_actor(p.observation_dim, context.size)
    inputs = context.inputs(p)
    tr = pc.simulate(p, policy=pc.ContextPolicy(mlp, tuple(inputs)), n_steps=400, seed=5)
    # Replaying its actions in an Environment of the same seed gives the observations the policy saw;
    # the numpy actor on each of them, followed by the context, gives the action taken.
    env = pc.Environment(p, seed=5)
    obs = env.observation()
    expected = []
    for a in tr.action:
        expected.append(numpy_actor(layers, scale, p.observation_dim, np.concatenate([obs, inputs])))
        obs, *_ = env.step(a)
    np.testing.assert_allclose(tr.action, expected, rtol=0, atol=1e-12)
    assert np.abs(tr.action).max() > 1e-3  # the actor does act
    # another context is another policy
    other = pc.simulate(p, policy=pc.ContextPolicy(mlp, tuple(-inputs)), n_steps=400, seed=5)
    assert not np.allclose(other.action[:50], tr.action[:50])


def test_load_context_policy_rebuilds_the_context_from_the_run(tmp_path):
    p = base()
    config = {"env": pc.params_to_dict(p),
              "context": {"fields": [f[0] for f in FIELDS], "low": [f[1] for f in FIELDS],
                          "high": [f[2] for f in FIELDS], "log": [f[3] for f in FIELDS]}}
    (tmp_path / "config.json").write_text(json.dumps(config))
    _, _, mlp = random_actor(p.observation_dim, len(FIELDS))
    pc.save_mlp(str(tmp_path / "actor_last.txt"), mlp)
    run = load_context_policy(tmp_path)
    assert run.field_names == ["stiffness", "damping", "slow_disturbance"]
    q = pc.params_from_dict({**pc.params_to_dict(p), "damping": 7.0})
    policy = run.at(q)
    assert policy.inputs == pytest.approx(tuple(normalised([60.0, 7.0, 0.9])), abs=1e-14)
    with pytest.raises(ValueError, match="'damping' = 12 lies outside"):
        run.at(pc.params_from_dict({**pc.params_to_dict(p), "damping": 12.0}))
    (tmp_path / "config.json").write_text(json.dumps({"env": pc.params_to_dict(p)}))
    with pytest.raises(ValueError, match="not a context policy"):
        load_context_policy(tmp_path)
