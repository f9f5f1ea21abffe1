"""The baselines: the wrapper and its reward, PPO and behaviour cloning."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import goalmap
from goalmap.baselines import bc, ppo
from goalmap.baselines.wrapper import InstructionEnv, evaluate, random_scores, rollout_instructions

#: A PPO small enough for bit-for-bit checks in a second or two.
TINY_PPO = dict(n_steps=128, batch_size=64, n_epochs=2)
TINY_BC = bc.BCConfig(epochs=5)


@pytest.fixture(scope="module")
def tasks():
    return {name: goalmap.make_task(name) for name in goalmap.TASK_NAMES}


def _state(model):
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def _assert_same_state(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


# -- the wrapper --------------------------------------------------------------------------


@pytest.mark.parametrize("name", goalmap.TASK_NAMES)
@pytest.mark.parametrize("variant", ["default", "alt", "random-binary"])
def test_wrapper_passes_check_env(name, variant):
    if variant == "alt":
        task = goalmap.make_task(name, action_space="alt")
    elif variant == "random-binary":
        task = goalmap.make_task(name, instruction_set="random-binary", seed=3)
    else:
        task = goalmap.make_task(name)
    env = InstructionEnv(task)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (2 + task.code_dim + 1,)
    assert env.action_space.shape == (task.act_dim,)


def test_wrapper_observation_and_instruction_draws(tasks):
    task = tasks["masspoint-traj"]
    env = InstructionEnv(task)
    draws = []
    for seed in (5, None, None, None, None, None, None, None):
        obs, info = env.reset(seed=seed)
        draws.append(info["instruction"])
        k = info["instruction"]
        np.testing.assert_array_equal(obs[2:-1], task.instructions[k])
        assert obs[-1] == 0.0
        np.testing.assert_allclose(obs[:2], [0.0, -0.8], atol=1e-6)
    again = [env.reset(seed=5)[1]["instruction"]] + [env.reset()[1]["instruction"] for _ in range(7)]
    assert draws == again  # drawn from the env's np_random
    assert len(set(draws)) > 1
    obs, _ = env.reset(options={"instruction": 7})
    np.testing.assert_array_equal(obs[2:-1], task.instructions[7])
    obs, *_ = env.step(np.zeros(1, np.float32))
    assert obs[-1] == pytest.approx(1 / task.max_steps)
    with pytest.raises(ValueError, match="instruction"):
        env.reset(options={"instruction": 10})


def _replay(task, demos, row, **kw):
    """Step a demonstration's actions through the wrapper; return positions, rewards, infos."""
    env = InstructionEnv(task, **kw)
    k = int(demos.instruction_indices[row])
    obs, _ = env.reset(seed=0, options={"instruction": k})
    out, rewards, infos = [obs[:2]], [], []
    for t in range(demos.lengths[row]):
        obs, r, term, trunc, info = env.step(demos.actions[row, t])
        out.append(obs[:2])
        rewards.append(r)
        infos.append(info)
        assert not trunc
        assert term == (t + 1 == demos.lengths[row])
    return np.array(out), np.array(rewards), infos


def test_reward_goal_task(tasks):
    # the book, chapter 5 (ours): -||pos - target|| / T, the last step charged for the steps left
    task = tasks["masspoint-goal"]
    demos = task.demonstrate(1, seed=2)
    for row in range(len(demos)):
        pos, rewards, _ = _replay(task, demos, row)
        L = demos.lengths[row]
        np.testing.assert_array_equal(pos, demos.obs[row, : L + 1])
        _, tgt = task.instruction_points([demos.instruction_indices[row]])
        d = np.linalg.norm(pos[1:].astype(np.float64) - tgt, axis=1)
        expected = -d / task.max_steps
        expected[-1] *= task.max_steps - L + 1
        np.testing.assert_allclose(rewards, expected, rtol=1e-12)
        # the return is minus the mean distance over the padded trajectory
        padded = demos.obs[row, 1:].astype(np.float64)
        assert rewards.sum() == pytest.approx(-np.linalg.norm(padded - tgt, axis=1).mean(), rel=1e-9)
    unscaled = _replay(task, demos, 0, scale_by_horizon=False, charge_remaining=False)[1]
    _, tgt = task.instruction_points([demos.instruction_indices[0]])
    np.testing.assert_allclose(unscaled, -np.linalg.norm(demos.obs[0, 1 : demos.lengths[0] + 1] - tgt, axis=1),
                               rtol=1e-6)


def test_the_benchmark_reward_is_pointmazes_exp_of_minus_the_distance(tasks):
    # reward="benchmark": Gymnasium-Robotics' PointMaze_*Dense-v3, exp(-||achieved - desired goal||) each
    # step, neither scaled by the horizon nor charged for an early end
    task = tasks["masspoint-goal"]
    demos = task.demonstrate(1, seed=2)
    for row in range(len(demos)):
        pos, rewards, _ = _replay(task, demos, row, reward="benchmark")
        _, tgt = task.instruction_points([demos.instruction_indices[row]])
        np.testing.assert_allclose(rewards, np.exp(-np.linalg.norm(pos[1:].astype(np.float64) - tgt, axis=1)),
                                   rtol=1e-6)
    config = ppo.PPOConfig(reward="benchmark")
    assert config.to_dict()["reward"] == "benchmark" and ppo.PPOConfig.from_dict(config.to_dict()) == config
    assert "reward" not in ppo.PPOConfig().to_dict()  # the default is not recorded: earlier runs keep their ids
    with pytest.raises(ValueError, match="reward"):
        ppo.PPOConfig(reward="sparse")


@pytest.mark.parametrize("remaining_route", [True, False])
def test_reward_trajectory_task_switches_after_the_waypoint(tasks, remaining_route):
    task = tasks["masspoint-traj"]
    demos = task.demonstrate(1, seed=0)
    r_touch = task.cfg.r_touch
    switched = 0
    for row in range(len(demos)):
        pos, rewards, infos = _replay(task, demos, row, remaining_route=remaining_route)
        way, tgt = task.instruction_points([demos.instruction_indices[row]])
        leg = np.linalg.norm(way[0] - tgt[0]) if remaining_route else 0.0
        passed = False
        for t, (r, info) in enumerate(zip(rewards, infos)):
            current = tgt[0] if passed else way[0]
            d = np.linalg.norm(pos[t + 1].astype(np.float64) - current)
            to_go = d if passed else d + leg
            left = task.max_steps - (t + 1) + 1 if t + 1 == len(rewards) else 1
            assert r == pytest.approx(-to_go / task.max_steps * left, rel=1e-12)
            passed = passed or d <= r_touch
            assert info["passed_waypoint"] == passed
        switched += passed
    assert switched > 0  # the demonstrator passes (some) waypoints within r_touch


@pytest.mark.parametrize("name", ["masspoint-goal", "masspoint-traj", "reacher-traj"])
def test_the_metric_reward_is_minus_the_metric_plus_shaping_that_telescopes(tasks, name):
    # reward="metric" (ours, Ng et al. 1999): each step gamma * Phi(s') - Phi(s), Phi = -(route left) / T and 0
    # at the end, and minus the task's metric at the last step; so the discounted return is the metric
    # less Phi(s_0), a constant of the instruction, whatever the policy did in between
    task, gamma = tasks[name], 0.9
    demos = task.demonstrate(1, seed=1)
    for row in range(min(len(demos), 6)):
        pos, rewards, _ = _replay(task, demos, row, reward="metric", gamma=gamma)
        k = int(demos.instruction_indices[row])
        score = task.score(demos.subset([row]), np.array([k]))[0]
        way, tgt = task.instruction_points([k])
        start = np.linalg.norm(pos[0].astype(np.float64) - (way[0] if task.kind == "traj" else tgt[0]))
        phi0 = -(start + (np.linalg.norm(way[0] - tgt[0]) if task.kind == "traj" else 0.0)) / task.max_steps
        ret = sum(gamma**t * r for t, r in enumerate(rewards))
        assert ret == pytest.approx(-(gamma ** (len(rewards) - 1)) * score - phi0, rel=1e-6, abs=1e-9)
    with pytest.raises(ValueError, match="reward"):
        InstructionEnv(task, reward="sparse")
    with pytest.raises(ValueError, match="gamma"):
        InstructionEnv(task, reward="metric", gamma=0.0)


def test_rollout_instructions_matches_the_task_rollout(tasks):
    for name in ("masspoint-goal", "reacher-traj"):
        task = tasks[name]
        traj = rollout_instructions(task, lambda o: np.zeros((len(o), task.act_dim)))
        ref = task.rollout(np.zeros((task.n_instructions, task.param_dim)))  # tanh(0) = 0: the same actions
        np.testing.assert_array_equal(traj.lengths, ref.lengths)
        np.testing.assert_allclose(traj.obs, ref.obs, atol=1e-6)
        np.testing.assert_array_equal(evaluate(task, lambda o: np.zeros((len(o), task.act_dim))),
                                      task.score(traj, np.arange(task.n_instructions)))


def test_random_scores_are_seeded(tasks):
    a = random_scores(tasks["masspoint-goal"], 4, seed=1)
    assert a.shape == (5, 4)
    np.testing.assert_array_equal(a, random_scores(tasks["masspoint-goal"], 4, seed=1))
    assert not np.array_equal(a, random_scores(tasks["masspoint-goal"], 4, seed=2))


# -- PPO ----------------------------------------------------------------------------------


def test_ppo_configs_record_their_sources(tasks):
    assert ppo.PPOConfig.for_task(tasks["masspoint-goal"]) == ppo.PPOConfig()
    r = ppo.PPOConfig.for_task(tasks["reacher-traj"])
    assert "Reacher-v2" in r.source and r.normalize_obs and r.gamma == 0.9 and r.n_steps == 512
    assert ppo.PPOConfig.from_dict(r.to_dict()) == r


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-goal"])
def test_ppo_is_deterministic(tasks, name):
    task = tasks[name]
    config = replace(ppo.PPOConfig.for_task(task), **TINY_PPO)
    a = ppo.train(task, 300, seed=4, config=config, eval_at=[0, 128, 200, 256, 300])
    b = ppo.train(task, 300, seed=4, config=config, eval_at=[0, 128, 200, 256, 300])
    _assert_same_state(_state(a.model), _state(b.model))
    assert a.curve == b.curve
    c = ppo.train(task, 300, seed=5, config=config)
    assert any(not torch.equal(v, _state(c.model)[k]) for k, v in _state(a.model).items())
    assert a.model.num_timesteps == 300  # the budget counts steps exactly
    if config.normalize_obs:
        np.testing.assert_array_equal(a.normalization.obs_mean, b.normalization.obs_mean)


@pytest.mark.parametrize("n_envs,reward", [(1, "dense"), (3, "dense"), (3, "metric")])
def test_batched_environments_are_dummyvecenv_bit_for_bit(tasks, n_envs, reward):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from goalmap.baselines.vec_env import InstructionVecEnv, batched

    for name, task in tasks.items():
        if not batched(task):
            continue
        ref = DummyVecEnv([lambda: InstructionEnv(task, reward=reward) for _ in range(n_envs)])
        mine = InstructionVecEnv(task, n_envs, reward=reward)
        ref.seed(7), mine.seed(7)
        a, b = ref.reset(), mine.reset()
        assert a.dtype == b.dtype and np.array_equal(a, b), name
        rng, ends = np.random.default_rng(0), 0
        for _ in range(500):  # random actions end many episodes, on walls and targets, and at the step limit
            act = np.clip(rng.normal(0.0, 1.0, (n_envs, task.act_dim)), -1, 1).astype(np.float32)
            (oa, ra, da, ia), (ob, rb, db, ib) = ref.step(act), mine.step(act)
            for x, y in ((oa, ob), (ra, rb), (da, db)):
                assert x.dtype == y.dtype and np.array_equal(x, y), name
            for x, y in zip(ia, ib):
                assert ("terminal_observation" in x) == ("terminal_observation" in y), name
                if "terminal_observation" in x:
                    assert np.array_equal(x["terminal_observation"], y["terminal_observation"]), name
                    ends += 1
        assert ends >= 5 * n_envs, name


def test_batched_environments_refuse_a_noisy_start():
    from goalmap.baselines.vec_env import InstructionVecEnv, batched

    task = goalmap.make_task("masspoint-goal").with_start_noise(0.05)
    assert not batched(task) and batched(goalmap.make_task("masspoint-goal"))
    with pytest.raises(ValueError, match="cannot be stepped in a batch"):
        InstructionVecEnv(task, 2)


@pytest.mark.parametrize("name", ["masspoint-traj", "reacher-goal"])
def test_ppo_trains_the_same_run_one_environment_at_a_time(tasks, name):
    """The speed-ups (environments stepped as one, unchecked distributions) change no run."""
    task = tasks[name]
    config = replace(ppo.PPOConfig.for_task(task), **TINY_PPO)
    fast = ppo.train(task, 400, seed=2, config=config, eval_at=[200, 400])
    with ppo.reference_stepping():
        ref = ppo.train(task, 400, seed=2, config=config, eval_at=[200, 400])
    _assert_same_state(_state(fast.model), _state(ref.model))
    assert fast.curve == ref.curve
    assert torch.distributions.Distribution._validate_args  # restored after training


def test_ppo_curve_is_what_a_shorter_budget_returns(tasks):
    task = tasks["masspoint-goal"]
    config = replace(ppo.MASSPOINT_PPO, **TINY_PPO)
    long = ppo.train(task, 300, seed=1, config=config, eval_at=[128, 200, 256])
    assert [c["steps"] for c in long.curve] == [128, 200, 256, 300]
    for point in long.curve[:3]:  # mid-rollout (200) and rollout ends (128, 256)
        short = ppo.train(task, point["steps"], seed=1, config=config)
        assert short.evaluate(task).tolist() == point["scores"]
        assert short.curve[-1]["score"] == point["score"]


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-traj"])
def test_ppo_save_load_round_trip(tasks, tmp_path, name):
    task = tasks[name]
    config = replace(ppo.PPOConfig.for_task(task), **TINY_PPO)
    f = ppo.train(task, 256, seed=0, config=config)
    f.save(tmp_path / "ppo")
    g = ppo.PPOFollower.load(tmp_path / "ppo", task)
    _assert_same_state(_state(f.model), _state(g.model))
    obs = np.random.default_rng(0).uniform(-1, 1, (64, f.spec["observation_dim"])).astype(np.float32)
    np.testing.assert_array_equal(f.act(obs), g.act(obs))
    np.testing.assert_array_equal(f.evaluate(task), g.evaluate(task))
    assert g.curve == f.curve and g.config == f.config
    if config.normalize_obs:
        for key in ppo.Normalization.KEYS:
            np.testing.assert_array_equal(getattr(f.normalization, key), getattr(g.normalization, key))
    for other in (tasks["reacher-goal" if name == "masspoint-goal" else "masspoint-goal"],
                  task.with_instructions("random-binary", seed=0)):  # another task; codes too large
        with pytest.raises(ValueError, match="does not fit"):
            ppo.PPOFollower.load(tmp_path / "ppo", other)


def test_ppo_load_errors(tasks, tmp_path):
    task = tasks["reacher-goal"]
    f = ppo.train(task, 64, seed=0, config=replace(ppo.REACHER_PPO, **TINY_PPO))
    with pytest.raises(FileNotFoundError, match="ppo.json"):
        ppo.PPOFollower.load(tmp_path / "nothing", task)
    f.save(tmp_path / "a")
    (tmp_path / "a" / "vecnormalize.npz").unlink()
    with pytest.raises(FileNotFoundError, match="vecnormalize.npz"):
        ppo.PPOFollower.load(tmp_path / "a", task)
    f.save(tmp_path / "b")
    data = (tmp_path / "b" / "model.zip").read_bytes()
    (tmp_path / "b" / "model.zip").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="model.zip"):
        ppo.PPOFollower.load(tmp_path / "b", task)
    f.save(tmp_path / "c")
    (tmp_path / "c" / "ppo.json").write_text("{ truncated")
    with pytest.raises(ValueError, match="ppo.json"):
        ppo.PPOFollower.load(tmp_path / "c", task)


def test_ppo_goes_on_training_on_a_new_instruction_set(tasks):
    # experiment E2: one code slot for both sets, the second run starts from the first
    task = tasks["reacher-goal"]
    new = task.with_instructions("random-binary", seed=0)
    config = replace(ppo.REACHER_PPO, **TINY_PPO)
    first = ppo.train(task, 256, seed=0, config=config, code_dim=new.code_dim)
    assert first.spec["code_dim"] == 8 and first.spec["observation_dim"] == 11
    before = _state(first.model)
    norm_before = first.normalization.obs_mean.copy()
    second = ppo.train(new, 256, seed=1, init=first, eval_at=[0])
    assert second.curve[0]["scores"] == first.evaluate(new).tolist()  # starts where first stopped
    _assert_same_state(before, _state(first.model))  # and leaves it untouched
    np.testing.assert_array_equal(norm_before, first.normalization.obs_mean)
    assert second.normalization.obs_count > first.normalization.obs_count
    assert second.evaluate(new).shape == (5,)
    with pytest.raises(ValueError, match="code_dim"):
        ppo.train(task, 64, code_dim=3)
    with pytest.raises(ValueError, match="does not fit"):
        ppo.train(tasks["reacher-traj"], 64, init=first)
    with pytest.raises(TypeError, match="init"):
        ppo.train(task, 64, init="model.zip")


def test_ppo_bad_inputs(tasks):
    task = tasks["masspoint-goal"]
    for bad in (0, -5):
        with pytest.raises(ValueError, match="budget_steps"):
            ppo.train(task, bad)
    with pytest.raises(TypeError, match="budget_steps"):
        ppo.train(task, 1000.0)
    with pytest.raises(TypeError, match="task"):
        ppo.train("masspoint-goal", 1000)
    with pytest.raises(TypeError, match="config"):
        ppo.train(task, 1000, config={"n_steps": 64})
    with pytest.raises(ValueError, match="eval_at"):
        ppo.train(task, 1000, eval_at=[2000])
    with pytest.raises(ValueError, match="not both"):
        ppo.train(task, 1000, eval_at=[10], eval_every=10)
    with pytest.raises(ValueError, match="n_steps"):
        ppo.PPOConfig(n_steps=0)


def test_ppo_eval_grid():
    assert ppo.eval_grid(100_000) == list(ppo.EVAL_GRID)
    assert ppo.eval_grid(3000) == [1000, 2000, 3000]
    assert ppo.eval_grid(1000, eval_every=400) == [400, 800, 1000]
    assert ppo.eval_grid(1000, eval_at=[0, 500]) == [0, 500, 1000]


@pytest.mark.parametrize("variant", ["alt", "random-binary"])
def test_ppo_other_action_space_and_instruction_set(variant):
    kw = {"action_space": "alt"} if variant == "alt" else {"instruction_set": "random-binary", "seed": 0}
    task = goalmap.make_task("masspoint-traj", **kw)
    f = ppo.train(task, 128, config=replace(ppo.MASSPOINT_PPO, **TINY_PPO))
    assert f.evaluate(task).shape == (task.n_instructions,)
    with pytest.raises(ValueError, match="does not fit"):
        f.evaluate(goalmap.make_task("masspoint-goal", **kw))


#: The smallest budgets at which PPO clearly beat both references on seeds 0 to 3 (measured: MassPoint's
#: score, with experiment P1's settings, below 0.22 on every seed at 50,000 steps, 0.03 on seed 0; with SB3's
#: defaults it took 87,500 steps to stay below 0.2; Reacher's below 0.15 at 10,000 steps).
PPO_TEST_BUDGET = {"masspoint-goal": 50_000, "reacher-goal": 10_000}


def _ppo_beats_references(task, budget, random_factor, untrained_factor, config=None):
    random = random_scores(task, 20, seed=0).mean()
    f = ppo.train(task, budget, seed=0, eval_at=[0], config=config)
    untrained, trained = f.curve[0]["score"], f.curve[-1]["score"]
    assert trained < random_factor * random, (trained, random)
    assert trained < untrained_factor * untrained, (trained, untrained)


@pytest.mark.slow
def test_ppo_learns_masspoint_goal(tasks):
    """PPO on MassPoint, with the settings the experiments train it with (experiment P1's pick: SB3's
    defaults at three times the learning rate), beats random actions and its own untrained policy by a
    clear margin.

    Random actions score about 1.1; the untrained policy drives straight ahead (about 0.49), which
    already beats them, so the test asks for a quarter of the first and half of the second.
    """
    from goalmap.experiments.catalog.definitions import ppo_settings

    task = tasks["masspoint-goal"]
    config = ppo_settings(task, "full")
    assert config.learning_rate == pytest.approx(3 * ppo.MASSPOINT_PPO.learning_rate)  # P1's pick
    _ppo_beats_references(task, PPO_TEST_BUDGET["masspoint-goal"], 0.25, 0.5, config)


def test_ppo_learns_reacher_goal(tasks):
    """PPO (zoo settings) on Reacher improves on random actions (about 0.22) and on its start (about 0.27)."""
    _ppo_beats_references(tasks["reacher-goal"], PPO_TEST_BUDGET["reacher-goal"], 0.75, 0.6)


# -- behaviour cloning ----------------------------------------------------------------


def test_bc_pairs(tasks):
    task = tasks["masspoint-traj"]
    demos = task.demonstrate(2, seed=0)
    x, y = bc.pairs(task, demos)
    assert len(x) == len(y) == demos.steps
    row, t = 3, 4
    i = int(demos.lengths[:row].sum()) + t
    np.testing.assert_array_equal(x[i, :2], demos.obs[row, t])
    np.testing.assert_array_equal(x[i, 2:-1], task.instructions[demos.instruction_indices[row]])
    assert x[i, -1] == pytest.approx(t / task.max_steps)
    np.testing.assert_array_equal(y[i], demos.actions[row, t])


#: Demonstrations per instruction, and the margin allowed over the demonstrator's own mean score:
#: 15% and 10% of the success thresholds. Measured on seeds 0, 1, 2: MassPoint at most 0.013 above
#: the demonstrator, Reacher always below it.
BC_TEST_DEMOS = 20
BC_MARGIN = {"masspoint": 0.015, "reacher": 0.002}


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-goal"])
def test_bc_gets_near_the_demonstrator(tasks, name):
    task = tasks[name]
    demos = task.demonstrate(BC_TEST_DEMOS, seed=0)
    demo_score = task.score(demos, demos.instruction_indices).mean()
    f = bc.train(task, demos, seed=0)
    score = f.evaluate(task).mean()
    assert score <= demo_score + BC_MARGIN[task.arena], (score, demo_score)
    assert f.loss_curve[-1] < 0.7 * f.loss_curve[0]



def test_bc_is_deterministic_and_round_trips(tasks, tmp_path):
    task = tasks["masspoint-traj"]
    demos = task.demonstrate(2, seed=0)
    a = bc.train(task, demos, seed=3, config=TINY_BC)
    b = bc.train(task, demos, seed=3, config=TINY_BC)
    c = bc.train(task, demos, seed=4, config=TINY_BC)
    _assert_same_state(a.net.state_dict(), b.net.state_dict())
    assert a.loss_curve == b.loss_curve
    assert not torch.equal(a.net[0].weight, c.net[0].weight)
    a.save(tmp_path / "bc")
    g = bc.BCFollower.load(tmp_path / "bc")
    _assert_same_state(a.net.state_dict(), g.net.state_dict())
    obs = np.random.default_rng(0).uniform(-1, 1, (64, a.spec["observation_dim"])).astype(np.float32)
    np.testing.assert_array_equal(a.act(obs), g.act(obs))
    np.testing.assert_array_equal(a.evaluate(task), g.evaluate(task))
    assert g.loss_curve == a.loss_curve and g.config == a.config


def test_bc_load_errors(tasks, tmp_path):
    task = tasks["masspoint-goal"]
    f = bc.train(task, task.demonstrate(1, seed=0), config=TINY_BC)
    with pytest.raises(FileNotFoundError, match="bc.json"):
        bc.BCFollower.load(tmp_path / "nothing")
    f.save(tmp_path / "a")
    data = (tmp_path / "a" / "weights.pt").read_bytes()
    (tmp_path / "a" / "weights.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="weights.pt"):
        bc.BCFollower.load(tmp_path / "a")
    f.save(tmp_path / "b")
    (tmp_path / "b" / "bc.json").write_text("[]")
    with pytest.raises(ValueError, match="bc.json"):
        bc.BCFollower.load(tmp_path / "b")


def test_bc_bad_inputs(tasks):
    task = tasks["masspoint-goal"]
    demos = task.demonstrate(1, seed=0)
    with pytest.raises(TypeError, match="demos"):
        bc.train(task, demos.trajectories())  # observations only: no actions to clone
    with pytest.raises(TypeError, match="demos"):
        bc.train(task, demos.obs)
    with pytest.raises(ValueError, match="demos do not fit"):
        bc.train(tasks["reacher-goal"], demos)
    with pytest.raises(TypeError, match="config"):
        bc.train(task, demos, config={"epochs": 3})
    with pytest.raises(ValueError, match="epochs"):
        bc.BCConfig(epochs=0)
    with pytest.raises(ValueError, match="n_demos_grid"):
        bc.demo_curve(task, [0, 2])
    f = bc.train(task, demos, config=TINY_BC)
    with pytest.raises(ValueError, match="does not fit"):
        f.evaluate(tasks["masspoint-traj"])


@pytest.mark.parametrize("variant", ["alt", "random-binary"])
def test_bc_other_action_space_and_instruction_set(variant):
    kw = {"action_space": "alt"} if variant == "alt" else {"instruction_set": "random-binary", "seed": 0}
    for name in ("masspoint-traj", "reacher-goal"):
        task = goalmap.make_task(name, **kw)
        f = bc.train(task, task.demonstrate(1, seed=0), config=TINY_BC)
        assert f.evaluate(task).shape == (task.n_instructions,)


def test_bc_demo_curve(tasks):
    task = tasks["reacher-goal"]
    curve = bc.demo_curve(task, [1, 3], config=TINY_BC)
    assert [c["demos"] for c in curve] == [1, 3]
    assert curve[0]["steps"] < curve[1]["steps"]
    demos = task.demonstrate(3, seed=0)
    first = demos.subset(np.arange(len(demos))[np.arange(len(demos)) % 3 < 1])
    assert curve[0]["steps"] == first.steps  # nested: the first demonstration of each instruction
    assert curve[0]["score"] == pytest.approx(bc.train(task, first, config=TINY_BC).evaluate(task).mean())


# -- the lean policy (goalmap.baselines.lean) ----------------------------------------------

def _sb3_ppo(task, **policy_kwargs):
    from stable_baselines3 import PPO

    from goalmap.baselines.wrapper import InstructionEnv

    return PPO("MlpPolicy", InstructionEnv(task), n_steps=64, batch_size=32, seed=3, device="cpu",
               policy_kwargs=policy_kwargs or None)


def test_lean_policy_computes_what_the_policy_computes(tasks):
    """Actions, values, log-probabilities, entropies and gradients: Stable-Baselines3's, bit for bit."""
    from goalmap.baselines.lean import lean_policy

    policy = _sb3_ppo(tasks["reacher-goal"]).policy
    obs = torch.randn(37, policy.observation_space.shape[0], generator=torch.Generator().manual_seed(0))
    actions = torch.randn(37, policy.action_space.shape[0], generator=torch.Generator().manual_seed(1))

    def run():
        out = []
        with torch.no_grad():
            for deterministic in (False, True):
                torch.manual_seed(5)
                out += list(policy(obs, deterministic=deterministic))
        policy.zero_grad()
        values, log_prob, entropy = policy.evaluate_actions(obs, actions)
        (values.sum() + log_prob.sum() + entropy.sum()).backward()
        return out + [values, log_prob, entropy] + [p.grad.clone() for p in policy.parameters()]

    ref = run()
    with lean_policy(policy) as lean:
        assert lean and "forward" in vars(policy)
        got = run()
    assert "forward" not in vars(policy) and "evaluate_actions" not in vars(policy)  # its own functions back
    assert all(g.get("foreach") is None for g in policy.optimizer.param_groups)
    assert len(ref) == len(got)
    for a, b in zip(ref, got):
        assert a.shape == b.shape and torch.equal(a, b)


def test_lean_policy_leaves_other_shapes_alone(tasks):
    from goalmap.baselines.lean import lean_policy

    policy = _sb3_ppo(tasks["masspoint-goal"], activation_fn=torch.nn.ELU).policy
    with lean_policy(policy) as lean:
        assert not lean and "forward" not in vars(policy)
    with lean_policy(_sb3_ppo(tasks["masspoint-goal"]).policy, on=False) as lean:
        assert not lean


def test_ppo_trains_through_the_lean_policy(tasks, monkeypatch):
    """PPO's training uses the lean functions by default (so the same-run test above covers them)."""
    from goalmap.baselines import lean

    used = []
    original = lean._forward
    monkeypatch.setattr(lean, "_forward", lambda *a, **k: used.append(1) or original(*a, **k))
    ppo.train(tasks["masspoint-goal"], 128, seed=0, config=replace(ppo.MASSPOINT_PPO, **TINY_PPO))
    assert len(used) == 128
    used.clear()
    with ppo.reference_stepping():
        ppo.train(tasks["masspoint-goal"], 128, seed=0, config=replace(ppo.MASSPOINT_PPO, **TINY_PPO))
    assert not used
