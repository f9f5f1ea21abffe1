"""Trajectory encoders: f_goal, and f_traj (the GRU seq2seq autoencoder)."""

import numpy as np
import pytest
import torch

import goalmap
from goalmap.method.autoencoder import AutoencoderConfig, TrajectoryEncoder, torch_threads
from goalmap.method.encoders import GoalEncoder
from goalmap.tasks import Trajectories

TINY = AutoencoderConfig(latent_dim=4, hidden=16, epochs=6, batch_size=32, patience=6)


@pytest.fixture(scope="module")
def task():
    return goalmap.make_task("masspoint-traj")


@pytest.fixture(scope="module")
def rollouts(task):
    params = task.policy.sample(240, np.random.default_rng(0))
    return task.rollout(params)


def _bounds(task):
    low, high = task.goal_bounds
    return low[:2], high[:2]


@pytest.fixture(scope="module")
def encoder(task, rollouts):
    return TrajectoryEncoder.fit(rollouts, _bounds(task), config=TINY, seed=0)


def test_f_goal_is_the_final_observation(rollouts):
    enc = GoalEncoder()
    h = enc.encode(rollouts)
    assert enc.latent_dim == 2 and h.dtype == np.float64
    np.testing.assert_array_equal(h, rollouts.obs[np.arange(len(rollouts)), rollouts.lengths])
    with pytest.raises(ValueError, match="obs_dim"):
        GoalEncoder(3).encode(rollouts)


def test_f_traj_shapes_and_loss_curve(encoder, rollouts):
    h = encoder.encode(rollouts)
    assert h.shape == (len(rollouts), TINY.latent_dim) and h.dtype == np.float64
    rec = encoder.reconstruct(rollouts.subset(np.arange(5)))
    assert rec.shape == (5,) + rollouts.obs.shape[1:]
    curve = encoder.loss_curve
    assert 1 <= len(curve["train"]) == len(curve["holdout"]) <= TINY.epochs
    assert curve["train"][-1] < curve["train"][0]


def test_encoder_never_reads_the_padding(encoder, rollouts):
    short = np.flatnonzero(rollouts.lengths < rollouts.obs.shape[1] - 1)[:20]
    assert len(short) > 0
    tr = rollouts.subset(short)
    obs = tr.obs.copy()
    after = np.arange(obs.shape[1])[None, :] > tr.lengths[:, None]
    obs[after] = 123.0  # garbage after each end
    np.testing.assert_array_equal(encoder.encode(Trajectories(obs, tr.lengths)), encoder.encode(tr))


def test_seeded_determinism(task, rollouts, encoder):
    again = TrajectoryEncoder.fit(rollouts, _bounds(task), config=TINY, seed=0)
    other = TrajectoryEncoder.fit(rollouts, _bounds(task), config=TINY, seed=1)
    np.testing.assert_array_equal(again.encode(rollouts), encoder.encode(rollouts))
    assert again.loss_curve == encoder.loss_curve
    assert not np.array_equal(other.encode(rollouts), encoder.encode(rollouts))


def test_state_round_trip(encoder, rollouts):
    copy = TrajectoryEncoder.from_state(encoder.state(), encoder.model.state_dict())
    np.testing.assert_array_equal(copy.encode(rollouts), encoder.encode(rollouts))
    np.testing.assert_array_equal(copy.reconstruct(rollouts), encoder.reconstruct(rollouts))
    assert copy.loss_curve == encoder.loss_curve and copy.config == encoder.config


@pytest.mark.slow
def test_autoencoder_reconstructs_held_out_trajectories(task):
    """The AE reconstructs random controllers' trajectories it was not trained on."""
    rng = np.random.default_rng(1)
    train = task.rollout(task.policy.sample(400, rng))
    test = task.rollout(task.policy.sample(100, rng))
    config = AutoencoderConfig(epochs=150, patience=150)  # the default mini-batches of 64
    enc = TrajectoryEncoder.fit(train, _bounds(task), config=config, seed=0)
    err = enc.reconstruction_error(test)
    # Measured: mean error about 0.05 on the held-out 100, in 150 epochs of 6 mini-batches (half the time
    # of 100 epochs of 16 trajectories, which erred by about as much); a constant prediction of each
    # trajectory's mean position errs by 0.23. Bound: 0.08.
    spread = np.linalg.norm(test.obs - test.obs.mean(axis=1, keepdims=True), axis=-1).mean()
    assert err.mean() < 0.08 < spread / 2


def test_torch_threads_restores():
    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def test_bad_input(task, rollouts, encoder):
    with pytest.raises(ValueError, match="at least 2"):
        TrajectoryEncoder.fit(rollouts.subset(np.arange(1)), _bounds(task), config=TINY)
    with pytest.raises(ValueError, match="bounds"):
        TrajectoryEncoder.fit(rollouts, (np.zeros(3), np.ones(3)), config=TINY)
    bad = Trajectories(rollouts.obs[:3].copy(), rollouts.lengths[:3])
    bad.obs[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        encoder.encode(bad)
    with pytest.raises(ValueError, match="trajectories.obs must be"):
        encoder.encode(Trajectories(np.zeros((2, 10, 2), np.float32), np.array([3, 4])))
    with pytest.raises(TypeError, match="Trajectories"):
        encoder.encode(np.zeros((2, 51, 2)))
    with pytest.raises(ValueError, match="latent_dim"):
        AutoencoderConfig(latent_dim=0)
    with pytest.raises(ValueError, match="holdout"):
        AutoencoderConfig(holdout=0)
