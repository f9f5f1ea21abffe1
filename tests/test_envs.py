"""The four registered environments behave like Gymnasium environments."""

import inspect
import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import goalmap  # noqa: F401  (registers the ids)
from goalmap.envs import ENV_IDS

IDS = sorted(ENV_IDS)


def _rollout(env, seed, n_steps=40):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(n_steps):
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_rollouts_agree(env_id):
    a = _rollout(gym.make(env_id, start_noise=0.05), seed=3)
    b = _rollout(gym.make(env_id, start_noise=0.05), seed=3)
    c = _rollout(gym.make(env_id, start_noise=0.05), seed=4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip(env_id):
    env = gym.make(env_id)
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(_rollout(env, seed=1), _rollout(clone, seed=1))


@pytest.mark.parametrize("env_id", IDS)
def test_docstring_defaults_match_signature(env_id):
    cls = gym.spec(env_id).entry_point
    module, name = cls.split(":")
    cls = getattr(__import__(module, fromlist=[name]), name)
    doc = inspect.getdoc(cls)
    for heading in ("Description", "Action Space", "Observation Space", "Starting State",
                    "Episode End", "Arguments"):
        assert f"## {heading}" in doc, heading
    rows = re.findall(r"^\| `(\w+)` \| `([^`]*)` \|", doc, flags=re.M)
    assert rows
    params = inspect.signature(cls.__init__).parameters
    for arg, default in rows:
        assert arg in params, arg
        assert repr(params[arg].default).replace("'", '"') == default, (arg, default)


@pytest.mark.parametrize("env_id", IDS)
def test_info_carries_metric_terms(env_id):
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    assert info["dist_targets"].shape == (5,)
    assert ("dist_waypoints" in info) == ("Traj" in env_id)


def test_masspoint_step_rule():
    env = gym.make("goalmap/MassPointGoal-v0")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [0.0, -0.8])
    obs, *_ = env.step(np.array([0.0]))  # straight ahead, +y
    np.testing.assert_allclose(obs, [0.0, -0.75], atol=1e-7)
    obs, *_ = env.step(np.array([1.0]))  # turn by pi/8 to the left, then move
    h = np.pi / 2 + np.pi / 8
    np.testing.assert_allclose(obs, [0.05 * np.cos(h), -0.75 + 0.05 * np.sin(h)], atol=1e-7)


def test_masspoint_wall_ends_episode():
    env = gym.make("goalmap/MassPointGoal-v0")
    env.reset(seed=0)
    for t in range(50):
        obs, _, term, trunc, info = env.step(np.array([-1.0]) if t < 4 else np.array([0.0]))
        if term:
            break
    assert term and info["hit_wall"] and np.abs(obs).max() == pytest.approx(1.0)


def test_masspoint_target_ends_episode():
    env = gym.make("goalmap/MassPointGoal-v0", targets=[(0.0, -0.6), (0.5, 0.5)])
    env.reset(seed=0)
    for t in range(4):
        obs, _, term, trunc, info = env.step(np.array([0.0]))
        if term:
            break
    assert term and info["touched_target"] == 0 and t == 2  # at (0, -0.65), 0.05 away


def test_step_limit_truncates():
    env = gym.make("goalmap/ReacherGoal-v0")
    env.reset(seed=0)
    for t in range(15):
        _, _, term, trunc, _ = env.step(np.zeros(2))
    assert trunc and not term


def test_the_step_limit_is_the_environments_argument_not_a_time_limit():
    """No TimeLimit wrapper (max_episode_steps None): an episode made longer runs to its own max_steps."""
    assert all(gym.spec(env_id).max_episode_steps is None for env_id in IDS)
    env = gym.make("goalmap/MassPointGoal-v0", max_steps=100)
    assert "TimeLimit" not in str(env) and env.unwrapped.cfg.max_steps == 100
    env.reset(seed=0)
    for t in range(1, 101):
        _, _, term, trunc, _ = env.step(np.ones(1))  # the tightest circle: no wall, no target
        if term or trunc:
            break
    assert trunc and not term and t == 100


def test_gymnasium_imports_goalmap_for_an_id_that_names_it(tmp_path):
    """`gym.make("goalmap:goalmap/...")` in a program that never imports goalmap (the README's form)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    code = ("import sys, gymnasium as gym\n"
            "assert 'goalmap' not in sys.modules\n"
            "try:\n    gym.make('goalmap/MassPointGoal-v0')\nexcept gym.error.Error as exc:\n    print('unknown:', exc)\n"
            "env = gym.make('goalmap:goalmap/MassPointGoal-v0')\n"
            "print(type(env.unwrapped).__name__, env.reset(seed=0)[0].shape)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("unknown:") and "goalmap" in lines[0]  # without the module: not found
    assert lines[1] == "MassPointGoalEnv (2,)"


def test_reacher_starts_pointing_right():
    env = gym.make("goalmap/ReacherGoal-v0")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [0.21, 0.0], atol=1e-7)


def test_alt_action_spaces():
    assert gym.make("goalmap/MassPointGoal-v0", action_space="alt").action_space.shape == (2,)
    # Reacher alt: the same torque command moves the arm differently.
    a = _rollout(gym.make("goalmap/ReacherGoal-v0"), seed=0, n_steps=10)
    b = _rollout(gym.make("goalmap/ReacherGoal-v0", action_space="alt"), seed=0, n_steps=10)
    assert not np.allclose(a[1:], b[1:])


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(n + 1))
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(n, np.nan))


@pytest.mark.parametrize("targets", [[(0.1, 0.2, 0.3)], [], [(np.nan, 0.0)], [(5.0, 0.0)],
                                     [(0.2, 0.2), (0.2, 0.2)]])
def test_malformed_layout(targets):
    with pytest.raises(ValueError, match="targets"):
        gym.make("goalmap/MassPointGoal-v0", targets=targets)


def test_layout_at_start_rejected():
    with pytest.raises(ValueError, match="start"):
        gym.make("goalmap/MassPointGoal-v0", targets=[(0.0, -0.8)])
    with pytest.raises(TypeError, match="targets"):
        gym.make("goalmap/ReacherGoal-v0", targets="left")


def test_a_forked_process_can_roll_out_reacher_after_its_parent_did():
    # mujoco.rollout's persistent thread pool is a module global: a child forked after the parent
    # used it would wait forever for threads it does not have (goalmap gives it its own)
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent("""
        import numpy as np, goalmap
        from concurrent.futures import ProcessPoolExecutor
        task = goalmap.make_task("reacher-goal")
        params = task.policy.sample(32, np.random.default_rng(0))
        parent = task.rollout(params).obs

        def child(_):
            return goalmap.make_task("reacher-goal").rollout(params).obs

        if __name__ == "__main__":
            with ProcessPoolExecutor(2) as pool:
                assert all(np.array_equal(o, parent) for o in pool.map(child, range(2)))
            print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
