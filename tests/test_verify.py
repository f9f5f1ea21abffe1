"""``goalmap verify``: committed runs rerun and compared with their files."""

import json
import math
import shutil

import pytest

from goalmap.experiments import PROJECT_ROOT
from goalmap.experiments.results import stamp
from goalmap.experiments.verify import TOLERANCE, compare

RUN = "masspoint-goal-bc-onehot-s2-b331b80f00"  # a committed run of a few seconds


def test_compare_tells_equal_close_and_other_curves():
    a = [{"steps": 1, "score": 0.1, "scores": [0.1, 0.1]}, {"steps": 2, "score": 0.05, "scores": [0.05, 0.05]}]
    assert compare(a, json.loads(json.dumps(a))) == (True, 0.0, 0.0)
    b = json.loads(json.dumps(a))
    b[1]["score"], b[1]["scores"] = 0.052, [0.046, 0.058]
    same, means, each = compare(a, b)
    assert not same and math.isclose(means, 0.002) and math.isclose(each, 0.008)
    assert compare(a, a[:1])[1] == math.inf


def _copy(tmp_path, edit=None):
    src = PROJECT_ROOT / "results" / "language" / f"{RUN}.json"
    (tmp_path / "language").mkdir()
    dst = tmp_path / "language" / src.name
    if edit is None:
        shutil.copy(src, dst)
    else:
        data = json.loads(src.read_text())
        edit(data)
        dst.write_text(json.dumps(stamp(data)))
    return dst


def test_verify_reruns_a_committed_run_and_agrees(tmp_path, capsys):
    from goalmap.cli import main

    _copy(tmp_path)
    assert main(["verify", "--results", str(tmp_path), "--run", RUN, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert RUN in out and ("bit for bit" in out or "within tolerance" in out) and "1 of 1 agree" in out


def test_verify_says_when_a_run_differs(tmp_path, capsys):
    from goalmap.cli import main

    def worse(data):  # numbers the code does not compute, with a valid digest
        for p in data["curve"]:
            p["score"] += 10 * TOLERANCE

    _copy(tmp_path, worse)
    assert main(["verify", "--results", str(tmp_path), "--sample", "1", "--max-seconds", "1000", "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "differs" in out and "0 of 1 agree" in out
    with pytest.raises(SystemExit):
        main(["verify", "--sample", "0"])
    assert main(["verify", "--results", str(tmp_path), "--run", "nope"]) == 2
