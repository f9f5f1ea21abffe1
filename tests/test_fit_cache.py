"""The sweep's shared fits (goalmap.core.fit_cache): a hit is the fit, bit for bit, and never another budget's."""

import json
import time

import numpy as np
import pytest

import goalmap
from goalmap.core import fit_cache
from goalmap.experiments.catalog.curves import follower_curve
from goalmap.experiments.catalog.fits import follower_config
from goalmap.method.follower import InstructionFollower


@pytest.fixture(scope="module")
def setting():
    task = goalmap.make_task("masspoint-traj")
    buffer = goalmap.explore(task, 3_000, seed=0)
    demos = task.demonstrate(2, seed=0)
    return task, buffer, demos


def quick_follower():
    return InstructionFollower(follower_config("quick"))


def test_a_cached_encoder_is_the_fit_bit_for_bit(setting, tmp_path):
    task, buffer, demos = setting
    fresh = quick_follower().fit(task, buffer, demos, seed=3)
    with fit_cache.using(tmp_path):
        hits = fit_cache.STATS["hits"]
        first = quick_follower().fit(task, buffer, demos, seed=3)  # a miss: fitted and stored
        again = quick_follower().fit(task, buffer, demos, seed=3)  # a hit
        assert fit_cache.STATS["hits"] == hits + 1
        other_seed = quick_follower().fit(task, buffer, demos, seed=4)
        smaller = quick_follower().fit(task, buffer.head(2_000), demos, seed=3)
        assert fit_cache.STATS["hits"] == hits + 1  # another seed or another prefix is never a hit
    tr = demos.trajectories()
    for f in (first, again):
        assert np.array_equal(f.encoder.encode(tr), fresh.encoder.encode(tr))
        assert np.array_equal(f.evaluate(task), fresh.evaluate(task))
    assert not np.array_equal(other_seed.encoder.encode(tr), fresh.encoder.encode(tr))
    assert not np.array_equal(smaller.encoder.encode(tr), fresh.encoder.encode(tr))
    assert len(list((tmp_path / "encoders").glob("*.json"))) == 3


def test_the_key_is_the_data_not_the_budget(setting):
    _, buffer, _ = setting
    head = buffer.head(2_000)
    tr = head.trajectories()
    key = fit_cache.digest(tr.obs, tr.lengths)
    obs = tr.obs.copy()
    obs[0, 1, 0] += 1e-6  # one coordinate of one step
    assert fit_cache.digest(obs, tr.lengths) != key
    assert fit_cache.digest(buffer.trajectories().obs, buffer.trajectories().lengths) != key


def test_a_curve_with_the_cache_is_the_curve_without(setting, tmp_path):
    task, buffer, demos = setting
    grid = (1_000, 3_000)
    plain = follower_curve(task, buffer, demos, grid, 0, "quick")
    with fit_cache.using(tmp_path):
        first = follower_curve(task, buffer, demos, grid, 0, "quick")
        hits = fit_cache.STATS["hits"]
        second = follower_curve(task, buffer, demos, grid, 0, "quick")
        assert fit_cache.STATS["hits"] == hits + len(grid)  # every point found
        other = follower_curve(task, buffer, task.demonstrate(2, seed=1), grid, 0, "quick")
    assert plain == first == second
    assert other != plain  # other demonstrations: computed, not found


def test_a_damaged_entry_is_a_miss_and_is_written_again(setting, tmp_path):
    task, buffer, demos = setting
    with fit_cache.using(tmp_path):
        fresh = quick_follower().fit(task, buffer, demos, seed=0)
        (meta,) = (tmp_path / "encoders").glob("*.json")
        weights = meta.with_suffix(".pt")
        weights.write_bytes(weights.read_bytes()[:100])  # a truncated weights file
        with pytest.warns(UserWarning, match="does not read back"):
            again = quick_follower().fit(task, buffer, demos, seed=0)
        meta.write_text("{")  # a truncated header
        with pytest.warns(UserWarning, match="does not read back"):
            quick_follower().fit(task, buffer, demos, seed=0)
        json.loads(meta.read_text())  # written again, whole
    tr = demos.trajectories()
    assert np.array_equal(again.encoder.encode(tr), fresh.encoder.encode(tr))


def test_the_cache_is_off_by_default(setting, tmp_path):
    assert fit_cache.active() is None
    with fit_cache.using(tmp_path):
        assert fit_cache.active() == tmp_path
        with fit_cache.using(None):
            assert fit_cache.active() is None
    assert fit_cache.active() is None


def test_a_sweep_shares_fits_between_experiments(tmp_path):
    """E4's sigma = 0.1 on the quick grid is E1's follower again: found, not refitted, the same curve."""
    from goalmap.experiments import execute, plan_runs, run_sweep

    runs = (plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["ours"], seeds=[0])
            + plan_runs("noise-ablation", "quick", tasks=["masspoint-goal"], methods=["ours-sigma0.1"], seeds=[0]))
    paths = run_sweep(runs, execute, results_dir=tmp_path / "shared", jobs=1, progress=False)
    e1, e4 = (json.loads(p.read_text()) for p in paths)
    assert "fit_cache" not in e1 or e1["fit_cache"]["hits"] == 0
    assert e4["fit_cache"]["hits"] >= len(e4["curve"])  # every point of E4 was found
    alone = run_sweep(runs[1:], execute, results_dir=tmp_path / "alone", jobs=1, progress=False)
    assert json.loads(alone[0].read_text())["curve"] == e4["curve"]


def test_a_cached_reacher_plan_is_the_plan_bit_for_bit(tmp_path, monkeypatch):
    import importlib

    monkeypatch.delenv(fit_cache.PLAN_CACHE_ENV, raising=False)  # the sweep's cache alone
    reacher_demo = importlib.import_module("goalmap.envs.reacher.demonstrator")  # the module, not its function

    task = goalmap.make_task("reacher-traj")
    cfg = reacher_demo.PlanConfig(samples=16, elites=4, iterations=2, refine_above=1e9)  # no refining search
    way, tgt = task.instruction_points(np.array([0, 1]))
    reacher_demo._plan_cached.cache_clear()  # the process's own cache, in front of the fit cache
    fresh = reacher_demo.plan_reacher("default", task.targets, way[0], tgt[0], cfg)
    with fit_cache.using(tmp_path):
        hits = fit_cache.STATS["hits"]
        plans = []
        for _ in range(2):  # a miss, stored; then a hit
            reacher_demo._plan_cached.cache_clear()
            plans.append(reacher_demo.plan_reacher("default", task.targets, way[0], tgt[0], cfg))
        assert fit_cache.STATS["hits"] == hits + 1
        reacher_demo._plan_cached.cache_clear()
        other = reacher_demo.plan_reacher("default", task.targets, way[1], tgt[1], cfg)
        assert fit_cache.STATS["hits"] == hits + 1  # another instruction is never a hit
    reacher_demo._plan_cached.cache_clear()
    assert len(list((tmp_path / "reacher-plans").glob("*.npz"))) == 2
    for plan in plans:
        assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(plan, fresh))
    assert not np.array_equal(other[1], fresh[1])


def _slow_entry(folder, log):
    def compute():
        with open(log, "a") as f:
            f.write("computed\n")
        time.sleep(1.0)  # long enough for the other worker to ask for the entry meanwhile
        return (np.arange(3.0),)

    with fit_cache.using(folder):
        return fit_cache.arrays("test-arrays", {"x": 1}, compute)[0].tolist()


def test_workers_that_need_one_entry_at_once_compute_it_once(tmp_path, monkeypatch):
    import multiprocessing

    monkeypatch.delenv(fit_cache.PLAN_CACHE_ENV, raising=False)  # the sweep's own cache, as the workers share it
    log = tmp_path / "log"
    with multiprocessing.get_context("fork").Pool(2) as pool:
        out = pool.starmap(_slow_entry, [(str(tmp_path / "cache"), str(log))] * 2)
    assert out == [[0.0, 1.0, 2.0]] * 2
    assert log.read_text().count("computed") == 1


def test_the_plan_cache_named_by_the_environment_keeps_arrays_inside_and_outside_a_sweep(tmp_path, monkeypatch):
    calls = []

    def compute():
        calls.append(1)
        return (np.arange(4.0), np.eye(2))

    monkeypatch.delenv(fit_cache.PLAN_CACHE_ENV, raising=False)
    fit_cache.arrays("test-env", {"x": 2}, compute)
    assert len(calls) == 1 and not list(tmp_path.iterdir())  # off: computed, nothing kept
    monkeypatch.setenv(fit_cache.PLAN_CACHE_ENV, str(tmp_path / "plans"))
    first = fit_cache.arrays("test-env", {"x": 2}, compute)
    again = fit_cache.arrays("test-env", {"x": 2}, compute)
    assert len(calls) == 2 and all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(first, again))
    with fit_cache.using(tmp_path / "sweep"):  # a sweep reads what the processes before it planned
        fit_cache.arrays("test-env", {"x": 2}, compute)
    assert len(calls) == 2 and not (tmp_path / "sweep" / "test-env").exists()
    monkeypatch.delenv(fit_cache.PLAN_CACHE_ENV)
    with fit_cache.using(tmp_path / "sweep"):  # without it, in the sweep's own cache
        fit_cache.arrays("test-env", {"x": 2}, compute)
    assert len(calls) == 3 and len(list((tmp_path / "sweep" / "test-env").glob("*.npz"))) == 1
