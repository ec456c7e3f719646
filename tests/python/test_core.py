"""The compiled core seen from Python, against a numpy reference and its own invariants."""

import pickle

import numpy as np
import pytest

import pendulum_core as pc
from reference_model import rk4_rollout


def test_numpy_rk4_reproduces_the_cpp_trajectory():
    rng = np.random.default_rng(0)
    p = pc.make_params(w_tau=0.3, filter_factor=0.6, stiffness=300.0, inertia=90.0)
    n = 800
    actions = 0.05 * np.sin(np.arange(n) * 0.07) + 0.02 * rng.standard_normal(n)
    xi = rng.standard_normal(n)
    tr = pc.simulate(p, actions=actions, xi=xi, theta0=0.02, omega0=-0.01, stop_on_fall=False)
    ref = rk4_rollout(p, 0.02, -0.01, actions, xi)
    for key in ("theta", "omega", "tau_nc", "tau", "cop", "com", "reward"):
        np.testing.assert_allclose(getattr(tr, key), ref[key], rtol=0, atol=1e-12, err_msg=key)
    assert np.abs(tr.theta).max() > 1e-3  # the test moved the body


def test_simulate_equals_stepping_the_environment():
    p = pc.Params()
    policy = pc.pd_reference(p)
    tr = pc.simulate(p, policy=policy, duration=5.0, seed=13)
    env = pc.Environment(p, seed=13)
    obs = env.observation()
    for k in range(len(tr.t)):
        assert obs[0] == tr.theta[k] and obs[1] == tr.omega[k]
        action = (-policy.kp * obs[0] - policy.kd * obs[1]) / p.tau_max
        obs, reward, terminated, truncated, info = env.step(action)
        assert info["cop"] == tr.cop[k] and info["tau"] == tr.tau[k] and reward == tr.reward[k]


def test_mlp_policy_in_simulate_matches_python_loop():
    rng = np.random.default_rng(1)
    layers = [
        dict(weight=rng.normal(size=(8, 2)), bias=rng.normal(size=8), activation="relu"),
        dict(weight=rng.normal(size=(1, 8)) * 0.1, bias=np.zeros(1), activation="tanh"),
    ]
    net = pc.Mlp(layers, input_scale=np.array([10.0, 3.0]))
    p = pc.Params()
    tr = pc.simulate(p, policy=net, n_steps=300, seed=2, stop_on_fall=False)
    env = pc.Environment(p, seed=2)
    obs = env.observation()
    for k in range(300):
        a = net.forward(obs)[0]
        assert a == tr.action[k]
        obs, *_ = env.step(a)


def test_mlp_forward_matches_numpy():
    rng = np.random.default_rng(3)
    w1, b1 = rng.normal(size=(16, 3)), rng.normal(size=16)
    w2, b2 = rng.normal(size=(16, 16)), rng.normal(size=16)
    g2, n2 = rng.uniform(0.5, 2, size=16), rng.normal(size=16)
    w3, b3 = rng.normal(size=(2, 16)), rng.normal(size=2)
    net = pc.Mlp(
        [
            dict(weight=w1, bias=b1, activation="elu"),
            dict(weight=w2, bias=b2, activation="relu", norm_gain=g2, norm_bias=n2),
            dict(weight=w3, bias=b3, activation="tanh"),
        ],
        input_offset=np.array([0.1, 0.0, -0.2]),
        output_scale=np.array([2.0, 0.5]),
    )
    x = rng.normal(size=(50, 3))
    h = x - np.array([0.1, 0.0, -0.2])
    h = h @ w1.T + b1
    h = np.where(h > 0, h, np.expm1(h))
    h = h @ w2.T + b2
    h = (h - h.mean(1, keepdims=True)) / np.sqrt(h.var(1, keepdims=True) + 1e-5) * g2 + n2
    h = np.maximum(h, 0)
    expected = np.tanh(h @ w3.T + b3) * np.array([2.0, 0.5])
    np.testing.assert_allclose(net.forward(x), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(net.forward(x[0]), expected[0], rtol=1e-12, atol=1e-12)
    assert net.activations == ["elu", "relu", "tanh"]


def test_same_seed_same_trajectory_other_seed_differs():
    a = pc.simulate(seed=4, duration=10)
    b = pc.simulate(seed=4, duration=10)
    c = pc.simulate(seed=5, duration=10)
    assert np.array_equal(a.cop, b.cop) and np.array_equal(a.theta, b.theta)
    assert not np.array_equal(a.cop, c.cop)


def test_batch_environment_matches_single_environments():
    p = pc.make_params(max_steps=50)
    batch = pc.BatchEnvironment(p, num_envs=4, seed=10)
    singles = [pc.Environment(p, seed=10 + i) for i in range(4)]
    obs = batch.observation()
    for t in range(120):  # crosses two truncations: autoreset continues each stream
        actions = -2.0 * obs[:, 0] - 0.4 * obs[:, 1]
        obs, reward, term, trunc, info = batch.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr_, inf = env.step(actions[i])
            assert np.array_equal(info["final_observation"][i], o)
            assert r == reward[i] and te == term[i] and tr_ == trunc[i] and inf["cop"] == info["cop"][i]
            if te or tr_:
                o = env.reset()
            assert np.array_equal(obs[i], o)
    assert obs.shape == (4, 2) and reward.dtype == np.float64 and term.dtype == bool


def test_params_by_name_and_pickle():
    p = pc.Params()
    assert p.filter_factor == 0.83
    p.filter_factor = 0.35
    p.observe_torque = True
    q = pickle.loads(pickle.dumps(p))
    assert q.filter_factor == 0.35 and q.observe_torque and q.observation_dim == 3
    d = pc.params_to_dict(q)
    assert set(d) == set(pc.param_names()) and len(d) == 53  # 39 AP-model fields, 14 of the ML axis
    assert pc.params_from_dict(d).filter_factor == 0.35
    env = pc.Environment(q)
    obs, *_ = env.step(0.0)
    assert obs.shape == (3,)


@pytest.mark.parametrize(
    "field, value",
    [("mass", 0.0), ("mass", -65.0), ("length", 0.0), ("dt", 0.0), ("dt", -0.01),
     ("filter_factor", 0.0), ("filter_factor", 1.2), ("noise_amplitude", -1.0), ("max_steps", 0)],
)
def test_bad_parameters_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        pc.make_params(**{field: value})
    p = pc.Params()
    setattr(p, field, value)
    with pytest.raises(ValueError, match=field):
        pc.Environment(p)
    with pytest.raises(ValueError, match=field):
        pc.BatchEnvironment(p, num_envs=2)
    with pytest.raises(ValueError, match=field):
        pc.simulate(p, duration=1.0)


def test_bad_inputs_raise_clear_errors():
    env = pc.Environment()
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.nan)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.inf)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    batch = pc.BatchEnvironment(num_envs=3)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        batch.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"actions\[1\] is not finite"):
        batch.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="unknown model parameter 'filter'; did you mean 'filter_factor'"):
        pc.make_params(filter=0.5)
    with pytest.raises(ValueError, match="must be a number"):
        pc.make_params(mass="heavy")
    with pytest.raises(ValueError, match="xi must have shape"):
        pc.simulate(duration=1.0, xi=np.zeros(5))
    with pytest.raises(ValueError, match="input"):
        pc.simulate(policy=pc.Mlp([dict(weight=np.ones((1, 3)), bias=np.zeros(1))]), duration=1.0)
    with pytest.raises(ValueError, match="layer 1"):
        pc.Mlp([dict(weight=np.ones((4, 2)), bias=np.zeros(4)), dict(weight=np.ones((1, 3)), bias=np.zeros(1))])
    with pytest.raises(ValueError, match="unknown activation"):
        pc.Mlp([dict(weight=np.ones((1, 2)), bias=np.zeros(1), activation="swish")])
    with pytest.raises(ValueError, match="unknown key 'wieght'"):
        pc.Mlp([dict(wieght=np.ones((1, 2)), bias=np.zeros(1))])
    buf = pc.ReplayBuffer(8, obs_dim=2)
    buf.add([0, 0], [0], 0.0, [0, 0], False)
    with pytest.raises(ValueError, match="exceeds"):
        buf.sample(2)
    with pytest.raises(ValueError, match="obs must have 2"):
        buf.add([0, 0, 0], [0], 0.0, [0, 0], False)
    with pytest.raises(ValueError, match="finite"):
        pc.BatchEnvironment(num_envs=2).step([0.0, np.inf])
    # The interpreter is still alive and the environments still work.
    assert env.step(0.0)[0].shape == (2,)
