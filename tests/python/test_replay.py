"""Replay buffers from Python: ring semantics, and prioritized sampling against scipy."""

import numpy as np
import pytest
from scipy import stats

import pendulum_core as pc


def test_ring_wraparound_and_batch_layout():
    buf = pc.ReplayBuffer(capacity=5, obs_dim=2, action_dim=1, seed=0)
    for k in range(8):
        buf.add([k, -k], [k / 10], 10.0 * k, [k + 1, -k - 1], terminated=(k == 6), truncated=(k == 7), discount=0.9)
    assert len(buf) == 5 and buf.position == 3
    batch = buf.sample(5)
    assert batch["obs"].shape == (5, 2) and batch["obs"].dtype == np.float32
    assert batch["obs"].flags["C_CONTIGUOUS"]
    k = batch["obs"][:, 0]
    assert set(k) <= {3.0, 4.0, 5.0, 6.0, 7.0}
    np.testing.assert_array_equal(batch["reward"], 10 * k)
    np.testing.assert_array_equal(batch["next_obs"][:, 1], -k - 1)
    np.testing.assert_array_equal(batch["terminated"], (k == 6).astype(np.float32))
    np.testing.assert_array_equal(batch["truncated"], (k == 7).astype(np.float32))
    np.testing.assert_allclose(batch["discount"], 0.9)


def test_prioritized_frequencies_chi_square():
    alpha = 0.6
    buf = pc.PrioritizedReplayBuffer(capacity=10, obs_dim=2, alpha=alpha, seed=3)
    for k in range(10):
        buf.add([k, 0], [0], float(k), [k, 0], False)
    td = np.array([0.1, 2.0, 0.5, 0.02, 1.0, 3.0, 0.7, 0.3, 1.5, 0.05])
    buf.update_priorities(np.arange(10), td)
    expected_p = (np.abs(td) + 1e-6) ** alpha
    np.testing.assert_allclose(buf.priorities, expected_p, rtol=1e-12)
    counts = np.zeros(10)
    for _ in range(5000):
        counts += np.bincount(buf.sample(10, beta=0.4)["index"], minlength=10)
    result = stats.chisquare(counts, counts.sum() * expected_p / expected_p.sum())
    assert result.pvalue > 0.001, result  # significance 0.001


def test_prioritized_weights_and_priority_updates():
    buf = pc.PrioritizedReplayBuffer(capacity=16, obs_dim=2, alpha=1.0, seed=1)
    for k in range(4):
        buf.add([k, 0], [0], float(k), [k, 0], False)
    np.testing.assert_allclose(buf.priorities, 1.0)  # max priority for new transitions
    buf.update_priorities(np.array([0, 1, 2, 3]), np.array([1.0, -2.0, 4.0, 0.5]))
    p = np.array([1.0, 2.0, 4.0, 0.5]) + 1e-6
    beta = 0.7
    batch = buf.sample(4, beta=beta)
    i = batch["index"]
    w = (4 * p[i] / p.sum()) ** -beta / (4 * p.min() / p.sum()) ** -beta
    np.testing.assert_allclose(batch["weight"], w, rtol=1e-6)
    assert buf.max_priority == pytest.approx(4.0 + 1e-6)
    assert pc.annealed_beta(0.4, 25, 100) == pytest.approx(0.55)
    with pytest.raises(ValueError, match="td_error must have shape"):
        buf.update_priorities(np.array([0, 1]), np.array([1.0]))
