"""The metrics against cases computed by hand."""

import numpy as np
import pytest

from goalmap import Trajectories, make_task
from goalmap.core.metrics import goal_score, traj_score, traj_terms


def _traj(points, T=6):
    pts = np.asarray(points, dtype=np.float32)
    obs = np.repeat(pts[-1:], T + 1, axis=0)
    obs[: len(pts)] = pts
    return obs[None], np.array([len(pts) - 1])


def test_goal_score_is_final_distance():
    obs, L = _traj([(0, 0), (0.3, 0.4)])
    assert goal_score(obs, L, np.array([[0.0, 0.0]]))[0] == pytest.approx(0.5)


def test_traj_score_by_hand():
    # passes (1, 0) at distance 0 at t*=1, then gets within 0.3*sqrt(2)... of (1, 1) after t*
    obs, L = _traj([(0, 0), (1, 0), (1, 0.6), (0, 0)])
    way, tgt = np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])
    d1, d2, t_star = traj_terms(obs, L, way, tgt)
    assert t_star[0] == 1 and d1[0] == pytest.approx(0.0) and d2[0] == pytest.approx(0.4, abs=1e-6)
    assert traj_score(obs, L, way, tgt)[0] == pytest.approx(0.4, abs=1e-6)


def test_traj_score_only_counts_after_waypoint():
    # the target is visited first (t=1), the waypoint later (t=2): d2 is taken from t >= 2
    obs, L = _traj([(0, 0), (1, 1), (1, 0), (0.5, 0)])
    way, tgt = np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])
    expected = np.sqrt(0.0**2 + 1.0**2)
    assert traj_score(obs, L, way, tgt)[0] == pytest.approx(expected)


def test_padding_is_ignored():
    obs, L = _traj([(0, 0), (1, 0)], T=6)
    obs[0, 2:] = 100.0  # garbage after the end must not count
    assert goal_score(obs, L, np.array([[1.0, 0.0]]))[0] == pytest.approx(0.0)
    assert traj_score(obs, L, np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]))[0] == pytest.approx(0.0)


def test_task_score_uses_instruction_targets():
    task = make_task("masspoint-traj")
    k = 7  # waypoint 1, target 2
    assert task.meanings[k] == "pass waypoint 1, then reach target 2"
    way, tgt = task.waypoints[1], task.targets[2]
    obs, L = _traj([(0, -0.8), tuple(way), tuple(tgt + [0.0, 0.3])], T=50)
    score = task.score(Trajectories(obs, L), [k])[0]
    assert score == pytest.approx(0.3, abs=1e-6)
    with pytest.raises(ValueError, match="instruction_indices"):
        task.score(Trajectories(obs, L), [10])
