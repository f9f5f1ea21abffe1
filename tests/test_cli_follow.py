"""`goalmap follow` as a user meets it: --load shows what it does (table, figure, video), outputs land where the
flags say, a saved follower is not replaced silently, every phase longer than a second shows progress, and the
core install alone runs it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import goalmap
from goalmap.cli import main

ROOT = Path(__file__).resolve().parents[1]
FIT = ["follow", "masspoint-goal", "--budget-steps", "1500", "--demos", "1"]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A follower fitted and saved by the command line, with ``--video`` alone (it goes beside the follower)."""
    folder = tmp_path_factory.mktemp("cli") / "run"
    assert main([*FIT, "--quiet", "--save", str(folder), "--video"]) == 0
    return folder


def test_video_alone_goes_beside_the_saved_follower(saved):
    from PIL import Image

    assert (saved / "follower.json").is_file() and (saved / "follow.png").stat().st_size > 0
    assert Image.open(saved / "follow.gif").n_frames > 10


def test_load_writes_the_video_and_the_figure_it_is_asked_for(saved, tmp_path, capsys, monkeypatch):
    from PIL import Image

    monkeypatch.chdir(tmp_path)
    assert main(["follow", "masspoint-goal", "--load", str(saved), "--video", "v.gif", "--figure", "f.png",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert Image.open(tmp_path / "v.gif").n_frames > 10  # a path is taken as given, relative to here
    assert Image.open(tmp_path / "f.png").size[0] > 500
    assert "target" in out.splitlines()[1] and "(-0.700, +0.200)" in out  # the fitting run's table
    assert "threshold 0.1" in out and "video: v.gif" in out and "figure: f.png" in out
    scores = json.loads((saved / "scores.json").read_text())["scores"]
    assert f"{np.mean(scores):.4f}" in out  # the saved follower follows as it did when fitted


def test_load_without_figure_or_video_writes_nothing(saved, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in saved.iterdir())
    assert main(["follow", "masspoint-goal", "--load", str(saved), "--quiet"]) == 0
    assert sorted(p.name for p in saved.iterdir()) == before and not list(tmp_path.iterdir())
    assert "figure:" not in capsys.readouterr().out


def test_load_refuses_bad_outputs_before_following(saved, tmp_path, capsys):
    assert main(["follow", "masspoint-goal", "--load", str(saved), "--video", str(tmp_path / "v.mp4")]) == 2
    assert "--video" in capsys.readouterr().err
    assert main(["follow", "masspoint-goal", "--load", str(saved), "--figure", str(tmp_path / "f.gif")]) == 2
    assert "--figure" in capsys.readouterr().err
    assert main(["follow", "masspoint-goal", "--load", str(saved), "--overwrite"]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_save_onto_a_saved_follower_needs_overwrite(saved, capsys):
    before = (saved / "follower.json").read_bytes()
    assert main([*FIT, "--quiet", "--save", str(saved)]) == 2  # refused before any compute
    err = capsys.readouterr().err
    assert "holds a saved follower already" in err and "--overwrite" in err
    assert (saved / "follower.json").read_bytes() == before
    from goalmap.cli.args import check_output_dir

    check_output_dir(saved, "--save", follower=True, overwrite=True)  # allowed with --overwrite
    assert main([*FIT, "--quiet", "--overwrite"]) == 2
    assert "--overwrite needs --save" in capsys.readouterr().err


def test_video_path_rules(tmp_path):
    from goalmap.cli.follow import DEFAULT_VIDEO, video_path

    assert video_path(None, tmp_path, "masspoint-goal") is None
    assert video_path(DEFAULT_VIDEO, tmp_path, "masspoint-goal") == tmp_path / "follow.gif"
    assert video_path(DEFAULT_VIDEO, None, "masspoint-goal") == Path("follow-masspoint-goal.gif")
    assert video_path(Path("follow.gif"), tmp_path, "x") == Path("follow.gif")  # given: taken as given
    from goalmap.cli import build_parser

    args = build_parser().parse_args(["follow", "masspoint-goal", "--video", "--quiet"])
    assert args.video is DEFAULT_VIDEO and args.quiet


# -- progress -------------------------------------------------------------------------------
def test_every_phase_shows_progress_and_says_when_it_stops_short(saved, tmp_path, capsys):
    """The fitting run's bars: GEP ends where the buffer does, Dist_phi says it stopped early, CEM and the
    video have bars of their own."""
    assert main([*FIT, "--save", str(tmp_path / "run"), "--video"]) == 0
    err = capsys.readouterr().err.replace("\r", "\n")
    gep = [line for line in err.splitlines() if line.startswith("gep masspoint-goal")]
    assert gep and "budget spent" in gep[-1]
    done = gep[-1].split("|")[2].split()[0]  # "1473/1473": the bar ends full, at the buffer's steps
    assert done.split("/")[0] == done.split("/")[1]
    assert "CEM (Algorithm 2), 5 goals" in err and "video masspoint-goal" in err
    epochs = len(goalmap.InstructionFollower.load(tmp_path / "run").distance.curve["holdout"])
    assert ("Dist_phi: stopped early after" in err) == (epochs < 150)


def test_early_stopping_is_said():
    from goalmap.core.progress import early_stop_note

    note = early_stop_note("Dist_phi", 54, 150, 15, 39)
    assert note.startswith("Dist_phi: stopped early after 54 of 150 epochs") and "epoch 39" in note


def test_cem_bar_says_it_converged(capsys):
    from goalmap.method.cem import CEMConfig, cem

    res = cem(lambda X: np.sum(X ** 2, axis=-1), 2, ([-1.0, -1.0], [1.0, 1.0]), config=CEMConfig(), seed=0,
              progress=True)
    err = capsys.readouterr().err
    assert "CEM (Algorithm 2), 2 goals" in err
    if res.stop_reason == "converged":
        assert "converged" in err
    quiet = cem(lambda X: np.sum(X ** 2, axis=-1), 2, ([-1.0, -1.0], [1.0, 1.0]), config=CEMConfig(), seed=0)
    np.testing.assert_array_equal(quiet.goals, res.goals)  # the bar changes nothing computed
    assert capsys.readouterr().err == ""


def test_a_dry_run_with_nothing_measured_says_so(tmp_path, capsys):
    assert main(["experiment", "data-efficiency", "--profile", "quick", "--dry-run", "--task", "masspoint-goal",
                 "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "0 s of compute" not in out and "no estimate" in out


# -- the core install -------------------------------------------------------------------------
EXTRAS_ONLY = ("sentence_transformers", "wordllama", "ray", "jupytext", "jupyter_book", "myst_nb", "nbval",
               "ipywidgets", "ipykernel", "playwright", "hypothesis", "gymnasium_robotics", "jupyterlab", "pytest")


def test_goalmap_follow_needs_no_extra(tmp_path):
    """What `pip install -e .` installs is enough for `goalmap follow`: it imports no module of an extra."""
    code = f"""
import sys
from goalmap.cli import main
status = main(sys.argv[1:])
extras = sorted({{m.split(".")[0] for m in sys.modules}} & set({EXTRAS_ONLY!r}))
print("imported from extras:", extras)
sys.exit(status or (3 if extras else 0))
"""
    proc = subprocess.run([sys.executable, "-c", code, *FIT, "--quiet", "--save", str(tmp_path / "run"), "--video"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-500:] + proc.stderr[-2000:]
    assert "imported from extras: []" in proc.stdout and "mean score" in proc.stdout
    assert (tmp_path / "run" / "follow.gif").is_file()
    assert goalmap.InstructionFollower.load(tmp_path / "run").fitted
