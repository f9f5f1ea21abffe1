"""Faults and bad input: saved state cannot rot silently, outputs are checked before compute, clear errors.

Each test is one fault tried on purpose (a flipped byte, a failing save, a
killed writer, a wrong layout, a bad path, out-of-range input) and the
behaviour the library guarantees for it. The runner's faults (a killed
sweep, a corrupted result, concurrent sweeps) are in ``test_runner.py``.
"""

import json
import os
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import goalmap
from goalmap.core.trajectories import Trajectories
from goalmap.experiments.results import read_result
from goalmap.method.buffer import Buffer
from goalmap.method.distance import DistanceConfig
from goalmap.method.exploration import explore
from goalmap.method.follower import FollowerConfig, InstructionFollower

FAST = FollowerConfig(distance=DistanceConfig(epochs=3, batches_per_epoch=10, batch_size=128))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A small goal-task follower, saved once."""
    task = goalmap.make_task("masspoint-goal")
    buffer = explore(task, 2_000, seed=0)
    follower = InstructionFollower(FAST).fit(task, buffer, task.demonstrate(2, seed=0), seed=0)
    path = tmp_path_factory.mktemp("saved") / "follower"
    follower.save(path)
    return task, follower, path


def _copy(path, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(path, out)
    return out


# -- weights that rot ---------------------------------------------------------------------

def test_every_flipped_byte_of_a_weight_file_is_refused(saved, tmp_path):
    _, _, path = saved
    copy = _copy(path, tmp_path)
    data = (path / "distance.pt").read_bytes()
    rng = np.random.default_rng(0)
    for pos in rng.choice(len(data), size=40, replace=False):  # torch's zip reader checks no CRC
        bad = bytearray(data)
        bad[pos] ^= 0xFF
        (copy / "distance.pt").write_bytes(bytes(bad))
        with pytest.raises(ValueError, match="distance.pt"):
            InstructionFollower.load(copy)
    (copy / "distance.pt").write_bytes(data)
    InstructionFollower.load(copy)  # the intact file loads


def _flip_each(folder, names, load, tmp_path):
    """Flip one byte of each file of ``names`` in a copy of ``folder``; ``load`` must refuse every one."""
    import shutil

    for name in names:
        copy = tmp_path / f"flip-{name}"
        shutil.copytree(folder, copy)
        data = bytearray((copy / name).read_bytes())
        data[len(data) // 3] ^= 0x01
        (copy / name).write_bytes(bytes(data))
        with pytest.raises(ValueError, match=name):
            load(copy)


def test_a_flipped_byte_in_any_saved_file_is_refused(tmp_path):
    from dataclasses import replace

    from goalmap.baselines import bc, ppo
    from goalmap.method.autoencoder import AutoencoderConfig

    task = goalmap.make_task("reacher-traj")  # a follower with f_traj's weights too
    buffer = explore(task, 1_000, seed=0)
    demos = task.demonstrate(1, seed=0)
    config = replace(FAST, encoders={"gru-autoencoder": AutoencoderConfig(epochs=2, hidden=8, latent_dim=4)})
    InstructionFollower(config).fit(task, buffer, demos, seed=0).save(tmp_path / "ours")
    _flip_each(tmp_path / "ours", ["distance.pt", "encoder.pt", "buffer.npz"], InstructionFollower.load, tmp_path)
    bc.train(task, demos, seed=0, config=bc.BCConfig(epochs=2)).save(tmp_path / "bc")
    _flip_each(tmp_path / "bc", ["weights.pt"], bc.BCFollower.load, tmp_path)
    small = replace(ppo.PPOConfig.for_task(task), n_steps=64, batch_size=32, n_epochs=1)
    ppo.train(task, 64, seed=0, config=small).save(tmp_path / "ppo")
    _flip_each(tmp_path / "ppo", ["model.zip", "vecnormalize.npz"], lambda p: ppo.PPOFollower.load(p, task),
               tmp_path)


def test_non_finite_weights_are_refused(saved, tmp_path):
    task, follower, _ = saved
    with torch.no_grad():
        state = {k: v.clone() for k, v in follower.distance.net.state_dict().items()}
        follower.distance.net.out.weight.fill_(float("nan"))
    try:
        follower.save(tmp_path / "nan")
    finally:
        follower.distance.net.load_state_dict(state)
        follower.distance._weights = None
    with pytest.raises(ValueError, match="not finite"):
        InstructionFollower.load(tmp_path / "nan")


# -- saves that fail ----------------------------------------------------------------------

def test_a_save_that_fails_midway_leaves_the_old_save_whole(saved, tmp_path, monkeypatch):
    task, follower, path = saved
    copy = _copy(path, tmp_path)
    before = {f.name: f.read_bytes() for f in copy.iterdir()}
    import goalmap.method.saved as fmod

    def boom(state, p):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fmod, "torch_save_atomic", boom)  # after buffer.npz is written
    with pytest.raises(OSError, match=f"no space left to save the follower in {copy}: the follower saved there"):
        follower.save(copy)
    assert {f.name: f.read_bytes() for f in copy.iterdir()} == before  # untouched
    assert [p.name for p in tmp_path.iterdir()] == ["copy"]  # no temporary folder left
    back = InstructionFollower.load(copy)
    assert np.array_equal(back.policy_for(task.instructions), follower.policy_for(task.instructions))


def test_a_killed_writer_leaves_nothing_the_next_write_keeps(tmp_path):
    task = goalmap.make_task("masspoint-goal")
    buffer = explore(task, 300, seed=0)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".buffer.npz.{dead.pid}.abc.tmp"
    stale.write_bytes(b"half a buffer")
    mine = tmp_path / f".buffer.npz.{os.getpid()}.abc.tmp"  # a live writer's: kept
    mine.write_bytes(b"in progress")
    buffer.save(tmp_path / "buffer.npz")
    assert not stale.exists() and mine.exists()
    mode = stat.S_IMODE((tmp_path / "buffer.npz").stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # the usual permissions, not mkstemp's 0600


def test_a_save_never_replaces_a_folder_of_other_files(saved, tmp_path):
    _, follower, _ = saved
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a saved follower"):
        follower.save(tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"


# -- a follower on another task -----------------------------------------------------------

def test_a_follower_refuses_a_task_of_another_layout(saved):
    task, follower, path = saved
    moved = goalmap.make_task("masspoint-goal", targets=task.targets[::-1] * 0.9)
    back = InstructionFollower.load(path)
    with pytest.raises(ValueError, match="targets"):
        back.evaluate(moved)
    with pytest.raises(ValueError, match="instructions"):
        back.evaluate(task.with_instructions(np.eye(5)[::-1]))  # the same codes, assigned otherwise
    back.evaluate(task)  # its own task


def test_load_of_an_inconsistent_header(saved, tmp_path):
    _, _, path = saved
    copy = _copy(path, tmp_path)
    header = json.loads((copy / "follower.json").read_text())
    header["info"] = None
    (copy / "follower.json").write_text(json.dumps(header))
    with pytest.raises(ValueError, match="info"):
        InstructionFollower.load(copy)


# -- bad files given to the loaders -------------------------------------------------------

def test_buffer_load_of_other_files(tmp_path):
    np.save(tmp_path / "a.npy", np.zeros(3))
    (tmp_path / "b.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    np.savez(tmp_path / "c.npz", header=np.array(json.dumps([1, 2])))
    for name in ("a.npy", "b.png", "c.npz"):
        with pytest.raises(ValueError, match="not a goalmap buffer"):
            Buffer.load(tmp_path / name)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=400))
def test_loaders_on_random_bytes(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("bytes")
    (folder / "buffer.npz").write_bytes(data)
    with pytest.raises(ValueError):
        Buffer.load(folder / "buffer.npz")
    (folder / "x.json").write_bytes(data)
    with pytest.raises(ValueError):
        read_result(folder / "x.json")
    (folder / "follower.json").write_bytes(data)
    with pytest.raises((ValueError, FileNotFoundError)):
        InstructionFollower.load(folder)


# -- smaller cases: clear errors naming the argument --------------------------------------

def test_small_cases_give_clear_errors():
    task = goalmap.make_task("masspoint-goal")
    params = task.policy.sample(4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="float32"):
        task.rollout(params * 1e39)  # finite in float64, not in float32
    tr = task.rollout(params)
    with pytest.raises(TypeError, match="instruction_indices"):
        task.score(tr, np.zeros(4))
    with pytest.raises(TypeError, match="instruction_indices"):
        task.score(tr, np.zeros(4, dtype=bool))
    with pytest.raises(ValueError, match="lengths"):
        Trajectories(tr.obs, -tr.lengths)
    with pytest.raises(ValueError, match="reach"):
        goalmap.make_task("reacher-goal", targets=[[0.2, 0.2]])  # inside the square, beyond the arm's reach
    for name in ("reacher-goal", "masspoint-goal"):
        env = goalmap.make_task(name).make_env().unwrapped
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(env.action_space.shape))
        env.reset(seed=0)
        for _ in range(env.cfg.max_steps):
            *_, term, trunc, _ = env.step(np.ones(env.action_space.shape))
            if term or trunc:
                break
        with pytest.raises(RuntimeError, match="ended"):
            env.step(np.zeros(env.action_space.shape))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 6), width=st.integers(0, 70), scale=st.sampled_from([0.0, 1.0, 1e3, 1e40, np.nan, np.inf]),
       idx=st.lists(st.integers(-2, 7), max_size=6))
def test_rollout_and_score_on_random_input(n, width, scale, idx):
    task = goalmap.make_task("masspoint-goal")
    params = np.full((n, width), scale)
    try:
        tr = task.rollout(params)
    except ValueError as exc:
        assert "params" in str(exc)
        return
    assert tr.obs.shape == (n, task.max_steps + 1, 2) and np.isfinite(tr.obs).all()
    try:
        scores = task.score(tr, np.asarray(idx, dtype=np.int64))
    except ValueError as exc:
        assert "instruction_indices" in str(exc)
        return
    assert scores.shape == (n,) and np.isfinite(scores).all()


@settings(max_examples=30, deadline=None)
@given(name=st.text(max_size=20), targets=st.one_of(st.none(), st.lists(st.lists(
    st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=3), max_size=4)))
def test_make_task_on_random_input(name, targets):
    for n in (name, "masspoint-goal"):
        try:
            task = goalmap.make_task(n, targets=targets)
        except (ValueError, TypeError) as exc:
            assert any(w in str(exc) for w in ("name", "targets")), exc
            continue
        assert len(task.targets) >= 1


# -- the command line: outputs checked before any compute ---------------------------------

def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "goalmap", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_cli_checks_its_outputs_before_computing(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    cases = [
        (["--save", str(a_file)], "--save"),
        (["--figure", str(tmp_path / "f.gif")], "--figure"),
        (["--figure", str(a_file / "f.png")], "--figure"),
        (["--demos", "1000000000000"], "GiB"),
    ]
    for extra, what in cases:
        t0 = time.perf_counter()
        r = _cli("follow", "masspoint-goal", "--budget-steps", "10000000", "--demos", "1", *extra, "--quiet")
        assert r.returncode == 2 and what in r.stderr, (extra, r.stderr)
        assert time.perf_counter() - t0 < 30  # refused at once: 10M steps were never explored
    r = _cli("experiment", "data-efficiency", "--results", str(a_file), "--quiet")
    assert r.returncode == 2 and "--results" in r.stderr


def test_python_m_goalmap_and_version():
    r = _cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"goalmap {goalmap.__version__}"
    r = _cli("experiment", "--help")
    assert "ours-sigma0.01" in r.stdout and "noise-ablation" in r.stdout and "example:" in r.stdout
    assert "masspoint-traj" in r.stdout


def test_an_unwritable_output_folder_is_refused_before_computing(tmp_path, monkeypatch):
    from goalmap import cli

    # as root every folder is writable: what the OS answers is simulated
    monkeypatch.setattr(cli.os, "access", lambda path, mode: False)
    with pytest.raises(ValueError, match="--save .*cannot write"):
        cli.check_output_dir(tmp_path / "new" / "run", "--save", follower=True)
    with pytest.raises(ValueError, match="--figure.*cannot write"):
        cli.check_output_file(tmp_path / "f.png", "--figure")


def test_a_figure_that_fails_cannot_lose_the_follower(tmp_path, monkeypatch):
    from goalmap import cli, plots

    def broken(*args, **kwargs):
        raise RuntimeError("the figure failed")

    monkeypatch.setattr(plots, "draw_followed", broken)
    with pytest.raises(RuntimeError, match="the figure failed"):
        cli.main(["follow", "masspoint-goal", "--budget-steps", "2000", "--demos", "1", "--quiet",
                  "--save", str(tmp_path / "run")])
    follower = goalmap.InstructionFollower.load(tmp_path / "run")  # saved whole before the figure
    assert follower.buffer.steps <= 2000 and (tmp_path / "run" / "scores.json").is_file()


@pytest.mark.parametrize("argv, flag", [
    (["follow", "masspoint-goal", "--budget-steps", "100", "--demos", "1", "--seed", str(2**64)], "--seed"),
    (["follow", "masspoint-goal", "--budget-steps", "100", "--demos", "1", "--seed", "-1"], "--seed"),
    (["experiment", "data-efficiency", "--dry-run", "--seeds", "0", "-1"], "--seeds"),
    (["experiment", "data-efficiency", "--dry-run", "--seeds", str(2**32)], "--seeds"),
])
def test_seeds_out_of_range_are_refused_naming_the_flag(argv, flag, capsys, tmp_path):
    from goalmap.cli import main

    with pytest.raises(SystemExit) as exc:  # before: an OverflowError traceback, or a failure inside the run
        main([*argv, "--save", str(tmp_path / "f")] if argv[0] == "follow" else [*argv, "--results", str(tmp_path)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and f"argument {flag}" in err and "[0, 2**32)" in err


def test_seeds_out_of_range_are_refused_by_the_library():
    from goalmap.core.checks import check_seed
    from goalmap.experiments import plan_runs

    with pytest.raises(ValueError, match=r"seed must lie in \[0, 2\*\*32\), got -1"):
        plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["bc"], seeds=[-1])
    with pytest.raises(ValueError, match="seed"):
        check_seed(2**32)
    assert check_seed(2**32 - 1) == 2**32 - 1
    with pytest.raises(TypeError, match="seed"):
        check_seed(True)


def test_a_save_onto_a_symlink_saves_into_its_target_and_keeps_the_link(saved, tmp_path):
    task, follower, _ = saved
    target, link = tmp_path / "target", tmp_path / "link"
    target.mkdir()
    link.symlink_to(target)
    follower.save(link)  # before: the swap moved the link aside and rmtree refused it, after all the compute
    assert link.is_symlink() and link.resolve() == target.resolve()
    assert (target / "follower.json").is_file() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    back = InstructionFollower.load(link)
    assert np.array_equal(back.policy_for(task.instructions), follower.policy_for(task.instructions))
    follower.save(link)  # again, onto the saved follower behind the link
    assert link.is_symlink() and InstructionFollower.load(target).info == follower.info


def test_booleans_are_not_coordinates(capsys):
    from goalmap.cli import main

    with pytest.raises(TypeError, match="booleans"):
        goalmap.make_task("masspoint-goal", targets=[[True, False], [0.5, 0.5]])  # before: taken as (1, 0)
    assert main(["follow", "masspoint-goal", "--budget-steps", "100", "--demos", "1",
                 "--targets", "[[true, false]]"]) == 2  # before any compute
    assert "targets must hold numbers, not booleans" in capsys.readouterr().err


@pytest.mark.parametrize("key, value, what", [("buffer_steps", -100, "buffer_steps"),
                                              ("buffer_entries", 2.5, "buffer_entries"),
                                              ("goal_bounds", [[float("nan"), -1.0], [1.0, 1.0]], "goal_bounds")])
def test_a_header_out_of_range_is_refused(saved, tmp_path, key, value, what):
    import json

    _, _, path = saved
    copy = _copy(path, tmp_path)
    header = json.loads((copy / "follower.json").read_text())
    header["info"][key] = value  # before: loaded without an error
    (copy / "follower.json").write_text(json.dumps(header))
    with pytest.raises(ValueError, match=f"info.{what}"):
        InstructionFollower.load(copy)


def test_a_version_1_header_is_refused_unless_asked_for(saved, tmp_path):
    import json

    task, follower, path = saved
    copy = _copy(path, tmp_path)
    header = json.loads((copy / "follower.json").read_text())
    header["version"] = 1
    del header["files"]  # version 1 had no digests: any distance.pt could be swapped in unseen
    (copy / "follower.json").write_text(json.dumps(header))
    with pytest.raises(ValueError, match="version 1"):  # before: loaded, digests skipped
        InstructionFollower.load(copy)
    back = InstructionFollower.load(copy, allow_version_1=True)  # an explicit choice
    assert np.array_equal(back.policy_for(task.instructions), follower.policy_for(task.instructions))


_SAVER = """
import sys
from goalmap.method.follower import InstructionFollower
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
follower = InstructionFollower.load(src)
for _ in range(n):
    follower.save(dst)
"""


def test_a_load_during_saves_returns_one_whole_save_or_refuses(saved, tmp_path):
    """Probe 3: two processes saving two followers to one folder, a third loading in a loop: every load is
    one whole save (its weights and buffer from the same save), and none is refused (before: 9 false errors
    and one mix in 5,855 loads)."""
    task, follower, path = saved
    other = InstructionFollower(FAST).fit(task, explore(task, 1_000, seed=1), task.demonstrate(2, seed=1), seed=1)
    other_path = other.save(tmp_path / "other")
    whole = {(len(f.buffer), float(f.distance.net.out.bias.detach())) for f in (follower, other)}
    assert len(whole) == 2
    dst = tmp_path / "shared"
    follower.save(dst)
    script = tmp_path / "saver.py"
    script.write_text(_SAVER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    savers = [subprocess.Popen([sys.executable, str(script), str(src), str(dst), "40"], env=env)
              for src in (path, other_path)]
    loads, refused = 0, []
    while any(p.poll() is None for p in savers) or loads < 20:
        try:
            got = InstructionFollower.load(dst)
        except (ValueError, FileNotFoundError) as exc:
            refused.append(str(exc))
            continue
        loads += 1
        assert (len(got.buffer), float(got.distance.net.out.bias.detach())) in whole  # never a mix
    assert all(p.wait() == 0 for p in savers)
    assert not refused, refused[:3]
    assert InstructionFollower.load(dst).fitted  # the folder ends with one whole save


def test_a_load_that_lists_an_old_save_being_removed_reads_the_new_one(saved, monkeypatch):
    """The rare case behind one refusal in CI: the folder listed was the old save, swapped out and being
    removed file by file as it was listed, so its listing lacks files its follower.json records. The load
    reads the folder again; a file that stays missing is still reported by name."""
    from goalmap.method import saved as smod

    _, follower, path = saved
    real, calls = smod.read_dir_once, []

    def half_removed(p):
        calls.append(p)
        files = real(p)
        return {k: v for k, v in files.items() if k != "distance.pt"} if len(calls) == 1 else files

    monkeypatch.setattr(smod, "read_dir_once", half_removed)
    got = InstructionFollower.load(path)
    assert len(calls) == 2 and len(got.buffer) == len(follower.buffer)
    monkeypatch.setattr(smod, "read_dir_once", lambda p: {k: v for k, v in real(p).items() if k != "distance.pt"})
    with pytest.raises(FileNotFoundError, match="missing distance.pt"):
        InstructionFollower.load(path)


def test_layouts_are_capped_and_a_large_one_gets_no_figure(tmp_path, capsys):
    """Probe 7: before, 1000 targets were taken and the figure step ran past 300 s at 1.95 GB."""
    from goalmap.cli import main
    from goalmap.envs.layouts import MAX_POINTS

    ring = lambda n, r: [[r * np.cos(a), r * np.sin(a)] for a in np.linspace(0.2, 2.9, n)]  # noqa: E731
    with pytest.raises(ValueError, match=f"more than goalmap takes \\({MAX_POINTS}"):
        goalmap.make_task("masspoint-goal", targets=ring(MAX_POINTS + 1, 0.6))
    code = main(["follow", "masspoint-goal", "--budget-steps", "300", "--demos", "1", "--quiet",
                 "--targets", json.dumps(ring(30, 0.6)), "--figure", str(tmp_path / "f.png")])
    out = capsys.readouterr().out
    assert code == 0 and "not drawn for 30 instructions" in out and not (tmp_path / "f.png").exists()


def test_a_full_disk_names_the_folder_and_keeps_the_last_save(saved, tmp_path, monkeypatch, capsys):
    """Probe 9: before, a full disk gave three chained raw OSError tracebacks naming no folder."""
    import errno

    from goalmap.cli import main
    from goalmap.core.io import DiskFull, write_json_atomic

    task, follower, path = saved
    target = _copy(path, tmp_path)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(DiskFull, match=f"no space left to save the follower in {target}: the follower saved"):
        follower.save(target)
    with pytest.raises(DiskFull, match=f"no space left for x.json in {tmp_path}"):
        write_json_atomic(tmp_path / "x.json", {"a": 1})
    code = main(["follow", "masspoint-goal", "--budget-steps", "300", "--demos", "1", "--quiet",
                 "--save", str(tmp_path / "new")])
    err = capsys.readouterr().err
    assert code == 1 and f"no space left to save the follower in {tmp_path / 'new'}: nothing was written" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    monkeypatch.undo()
    assert InstructionFollower.load(target).fitted  # the last save, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy"]  # nothing half-written left behind
