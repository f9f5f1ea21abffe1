"""The robust evaluation: perturbed starts, seeded, for ours and for the baselines."""

import numpy as np
import pytest

import goalmap
from goalmap.experiments.catalog.robustness import PerturbedStarts, perturbed_actor, perturbed_params, robustness_table


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-traj"])
def test_perturbed_starts_move_the_start_and_are_seeded(name):
    task = goalmap.make_task(name)
    noisy = task.with_start_noise(0.1)
    params = task.policy.sample(4, np.random.default_rng(0), -1.0, 1.0)
    a, b = noisy.rollout(params, seed=1), noisy.rollout(params, seed=1)
    assert np.array_equal(a.obs, b.obs)  # seeded: the same starts
    fixed = task.rollout(params)
    assert not np.allclose(a.obs[:, 0], fixed.obs[:, 0])  # the starts moved
    assert np.abs(a.obs[:, 0] - fixed.obs[:, 0]).max() < 0.15
    with pytest.raises(ValueError, match="start_noise"):
        task.with_start_noise(-0.1)
    assert noisy.identity()["name"] == task.name and noisy.instructions.tolist() == task.instructions.tolist()


def test_ours_and_a_baseline_under_the_protocol():
    task = goalmap.make_task("masspoint-goal")
    protocol = PerturbedStarts(start_noise=0.05, episodes=3)
    params = task.policy.sample(task.n_instructions, np.random.default_rng(0), -1.0, 1.0)
    ours = perturbed_params(task, params, protocol, seed=0)
    assert ours == perturbed_params(task, params, protocol, seed=0)
    assert ours != perturbed_params(task, params, protocol, seed=1)
    assert len(ours["scores"]) == task.n_instructions and 0.0 <= ours["success"] <= 1.0
    assert ours["episodes"] == 3 and ours["start_noise"] == 0.05

    def act(obs):  # a fixed closed-loop policy: steer towards the arena's centre
        return np.tile([0.5], (len(obs), task.act_dim))

    base = perturbed_actor(task, act, protocol, seed=0)
    assert base == perturbed_actor(task, act, protocol, seed=0)
    assert base != perturbed_actor(task, act, PerturbedStarts(start_noise=0.05, episodes=3, seed=7), seed=0)
    with pytest.raises(ValueError, match="episodes"):
        PerturbedStarts(episodes=0)


def test_per_code_the_protocol_scores_each_code_as_the_instruction_it_means():
    """English runs: one controller (or one observed code) per sentence, each scored as its instruction."""
    task = goalmap.make_task("masspoint-goal")
    protocol = PerturbedStarts(start_noise=0.05, episodes=2)
    params = task.policy.sample(task.n_instructions, np.random.default_rng(0), -1.0, 1.0)
    meant = np.array([3, 3, 0])
    mine = perturbed_params(task, params[meant], protocol, seed=0, instruction_indices=meant)
    whole = perturbed_params(task, params[[3, 3, 0]], protocol, seed=0, instruction_indices=[3, 3, 0])
    assert mine == whole and len(mine["scores"]) == 3
    # the same controllers meant as other instructions score differently
    assert mine["scores"] != perturbed_params(task, params[meant], protocol, seed=0,
                                              instruction_indices=[1, 1, 2])["scores"]
    with pytest.raises(ValueError, match="params"):
        perturbed_params(task, params, protocol, instruction_indices=meant)

    def act(obs):
        return np.tile([0.5], (len(obs), task.act_dim))

    codes = task.instructions[meant]
    base = perturbed_actor(task, act, protocol, seed=0, codes=codes, instruction_indices=meant)
    assert len(base["scores"]) == 3 and base == perturbed_actor(task, act, protocol, seed=0, codes=codes,
                                                                instruction_indices=meant)
    with pytest.raises(ValueError, match="codes and instruction_indices"):
        perturbed_actor(task, act, protocol, codes=codes)


def test_robustness_table_reads_the_final_points():
    def rec(method, seed, fixed, pert):
        return {"experiment": "data-efficiency", "task": "masspoint-goal", "method": method, "seed": seed,
                "curve": [{"steps": 10, "score": 1.0},
                          {"steps": 100, "score": fixed, "success": 1.0,
                           "perturbed": {"score": pert, "success": 0.5}}]}

    rows = robustness_table([rec("ours", 0, 0.1, 0.2), rec("ours", 1, 0.1, 0.4), rec("bc", 0, 0.3, 0.3),
                             {"experiment": "x", "task": "t", "method": "old", "seed": 0,
                              "curve": [{"steps": 1, "score": 0.0}]}])
    assert [(r["method"], r["n"]) for r in rows] == [("bc", 1), ("ours", 2)]  # records without it are left out
    ours = rows[1]
    assert ours["split"] is None and ours["perturbed"] == pytest.approx(0.3) and ours["fixed"] == pytest.approx(0.1)
    english = rec("ours-english", 0, 0.05, 0.6)  # perturbed on paraphrases: fixed-start numbers are theirs too
    english["curve"][-1]["perturbed"]["split"] = "paraphrase"
    english["curve"][-1]["splits"] = {"paraphrase": {"score": 0.25, "success": 0.7}}
    (row,) = robustness_table([english])
    assert row["split"] == "paraphrase" and row["fixed"] == 0.25 and row["fixed_success"] == 0.7
    low, high = ours["perturbed_interval"]
    assert low < 0.3 < high
