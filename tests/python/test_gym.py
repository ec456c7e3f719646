"""The Gymnasium interface: Gymnasium's own checks, equivalence with the raw core, seeding."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv

import pendulum_core as pc
from pendulum_core.model.gym_env import ENV_ID, THESIS_ID, InvertedPendulumSwayEnv, InvertedPendulumSwayVectorEnv


def test_gymnasium_env_checker_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any other checker warning fails the test
        warnings.filterwarnings("ignore", message=".*infinity.*")  # omega and tau are unbounded by design
        warnings.filterwarnings("ignore", message=".*needs a display.*")
        check_env(gymnasium.make(ENV_ID).unwrapped, skip_render_check=False)
        check_env(gymnasium.make(ENV_ID, observe_torque=True, render_mode="rgb_array").unwrapped)


def test_make_with_parameters_and_thesis_alias():
    env = gymnasium.make(ENV_ID, filter_factor=0.35, max_steps=20)
    assert env.unwrapped.params.filter_factor == 0.35
    thesis = gymnasium.make(THESIS_ID)
    assert thesis.unwrapped.params.filter_factor == 0.83
    assert thesis.unwrapped.params.noise_amplitude == pytest.approx(np.sqrt(40))
    assert thesis.unwrapped.params.max_steps == 1000
    with pytest.raises(ValueError, match="did you mean 'filter_factor'"):
        gymnasium.make(ENV_ID, filter_factr=0.3)
    with pytest.raises(ValueError, match="filter_factor"):
        gymnasium.make(ENV_ID, filter_factor=0.0)


def test_gym_env_equals_raw_core_for_same_seed_and_actions():
    env = gymnasium.make(ENV_ID, max_steps=400)
    core = pc.Environment(pc.make_params(max_steps=400), seed=0)
    obs, _ = env.reset(seed=42)
    np.testing.assert_array_equal(obs, core.reset(42))
    rng = np.random.default_rng(0)
    for _ in range(400):
        a = rng.uniform(-0.05, 0.05, size=1).astype(np.float32)
        o1, r1, te1, tr1, i1 = env.step(a)
        o2, r2, te2, tr2, i2 = core.step(float(a[0]))
        np.testing.assert_array_equal(o1, o2)
        assert (r1, te1, tr1) == (r2, te2, tr2) and i1 == i2
        if te1 or tr1:
            break
    assert tr1 or te1


def test_seeding_follows_gymnasium_rules():
    env = InvertedPendulumSwayEnv()
    a, _ = env.reset(seed=3)
    b, _ = env.reset()
    c, _ = env.reset(seed=3)
    d, _ = env.reset()
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(b, d)  # unseeded resets continue the seeded stream
    assert not np.array_equal(a, b)
    e, _ = InvertedPendulumSwayEnv().reset(seed=4)
    assert not np.array_equal(a, e)


def test_termination_and_truncation_are_separate():
    env = InvertedPendulumSwayEnv(max_steps=5, noise_amplitude=0.0)
    env.reset(seed=0, options={"theta0": 0.0, "omega0": 0.0})
    flags = [env.step([0.0])[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    env = InvertedPendulumSwayEnv(max_steps=1000)
    env.reset(seed=0, options={"theta0": 0.38, "omega0": 0.5})
    for _ in range(100):
        obs, _, terminated, truncated, _ = env.step([1.0])  # pushing forward: it falls
        if terminated:
            break
    assert terminated and not truncated and obs[0] > env.params.theta_max


def test_info_carries_torque_cop_com():
    env = InvertedPendulumSwayEnv(noise_amplitude=0.0, filter_factor=1.0)
    obs, _ = env.reset(seed=0, options={"theta0": 0.01, "omega0": 0.0})
    _, _, _, _, info = env.step([0.5])
    p = env.params
    assert info["tau_nc"] == pytest.approx(150.0) and info["tau"] == pytest.approx(150.0)
    assert info["com"] == pytest.approx(p.length * np.sin(0.01))
    assert info["cop"] == pytest.approx(-(150.0 - p.stiffness * 0.01) / (p.mass * p.gravity))


def test_rgb_array_frame_shows_the_body():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    assert (np.abs(frame.astype(int) - frame[0, 0].astype(int)).sum(axis=2) > 0).mean() > 0.01
    upright = InvertedPendulumSwayEnv(render_mode="rgb_array")
    upright.reset(seed=0, options={"theta0": 0.0})
    leaning = InvertedPendulumSwayEnv(render_mode="rgb_array")
    leaning.reset(seed=0, options={"theta0": 0.3})
    assert not np.array_equal(upright.render(), leaning.render())


def test_human_render_without_display_opens_nothing(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = InvertedPendulumSwayEnv(render_mode="human")
    with pytest.warns(UserWarning, match="needs a display"):
        env.reset(seed=0)
    env.step([0.0])
    env.close()


def test_vector_env_matches_sync_vector_env_of_single_envs():
    n, p = 4, dict(max_steps=30)
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **p)
    assert isinstance(vec, InvertedPendulumSwayVectorEnv)
    ref = SyncVectorEnv([lambda: InvertedPendulumSwayEnv(**p) for _ in range(n)],
                        autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    o1, _ = vec.reset(seed=7)
    o2, _ = ref.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    finished = 0
    for _ in range(70):
        a = rng.uniform(-0.02, 0.02, size=(n, 1)).astype(np.float32)
        r1 = vec.step(a)
        r2 = ref.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        if "final_obs" in r2[4]:
            np.testing.assert_array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
            for i in np.flatnonzero(r2[4]["_final_obs"]):
                np.testing.assert_array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
                finished += 1
        if "cop" in r2[4]:  # SyncVectorEnv drops it where every sub-environment was reset
            live = r2[4]["_cop"]
            np.testing.assert_array_equal(r1[4]["cop"][live], r2[4]["cop"][live])
    assert finished >= n  # autoreset was exercised
    assert vec.observation_space.shape == (n, 2) and vec.action_space.shape == (n, 1)
    with pytest.raises(ValueError, match="actions must have shape"):
        vec.step(np.zeros((n, 2)))


def test_stable_baselines3_trains_a_few_thousand_steps(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3", exc_type=ImportError,
                              reason="optional extra: pip install 'pendulum_core[sb3]' (and a torch that imports)")
    env = gymnasium.make(ENV_ID)
    model = sb3.TD3("MlpPolicy", env, learning_starts=500, policy_kwargs=dict(net_arch=[64, 64]), seed=0, verbose=0)
    model.learn(total_timesteps=2000)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (1,) and np.all(np.abs(action) <= 1)
