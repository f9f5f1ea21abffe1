"""The README's code runs as written: each of its Python blocks in a fresh interpreter, on a small budget."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
#: The README's exploration budget, and the one the test runs (the code is otherwise the README's).
BUDGET, SMALL = "10_000", "1_500"


def test_the_readme_shows_explore_fit_follow_and_gymnasium():
    assert len(BLOCKS) >= 3
    library = BLOCKS[0]
    for call in ("make_task(", "demonstrate(", "explore(", ".fit(", ".follow(", "task.meanings", ".save("):
        assert call in library, call
    gym_block = next(b for b in BLOCKS if "gym.make" in b)
    assert '"goalmap:goalmap/' in gym_block and "import goalmap" not in gym_block  # the form without the import


@pytest.mark.parametrize("number", range(len(BLOCKS)))
def test_a_readme_block_runs(number, tmp_path):
    code = BLOCKS[number].replace(BUDGET, SMALL)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    if "follower.save" in code:
        assert re.search(r"reach target 0: \d\.\d{3} (followed|missed)", proc.stdout), proc.stdout
        assert (tmp_path / "runs" / "mine" / "follower.json").is_file()
    if "print(trajectories)" in code:
        assert proc.stdout.startswith("Trajectories(n=1024, obs=1024x51x2 float32, lengths ")
        assert "array(" not in proc.stdout
    if "gym.make" in code:
        assert proc.stdout.strip() == "50"
