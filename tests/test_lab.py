"""The chapters in JupyterLab: `make lab` as root and as a user, installing the [lab] extra once; chapters
paired with their notebooks (notebooks/jupytext.toml), so that a save in Lab writes back to the text."""

import importlib.util
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = sorted((ROOT / "notebooks").glob("*.md"))


def _make_n(*args, env=None):
    return subprocess.run(["make", "--no-print-directory", "-n", *args], cwd=ROOT, capture_output=True, text=True,
                          check=True, env=env).stdout.splitlines()


def _stamps(venv: Path) -> None:
    """Both stamps of a set-up `.venv` (the Makefile's names), in a scratch folder."""
    key = subprocess.run("cat pyproject.toml constraints.txt | cksum | cut -d' ' -f1", shell=True, cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.strip()
    (venv / "bin").mkdir(parents=True)
    (venv / f".installed-{key}").touch()
    (venv / f".lab-{key}").touch()


def test_make_lab_installs_the_lab_extra_once(tmp_path):
    venv = tmp_path / "venv"
    first = _make_n("lab", f"VENV={venv}")
    assert any("pip install" in line and ".[lab]" in line for line in first)  # nothing installed yet
    _stamps(venv)
    again = _make_n("lab", f"VENV={venv}")
    assert not any("pip install" in line for line in again), again  # installed: no pip on the next call
    assert again[-1].startswith(f"{venv}/bin/jupyter-lab") and again[-1].endswith("notebooks")


@pytest.mark.skipif(os.getuid() != 0, reason="checks the flag a root user needs")
def test_make_lab_allows_root_only_as_root(tmp_path):
    venv = tmp_path / "venv"
    _stamps(venv)
    assert "--allow-root" in _make_n("lab", f"VENV={venv}")[-1].split()
    user = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "make",
                           "--no-print-directory", "-n", "lab", f"VENV={venv}"], cwd=ROOT, capture_output=True,
                          text=True, env={**os.environ, "HOME": str(tmp_path)})
    if user.returncode != 0:
        pytest.skip(f"cannot run make as another user here: {user.stderr.strip()[:200]}")
    assert "--allow-root" not in user.stdout.splitlines()[-1].split()


def test_the_chapters_are_paired_with_notebooks():
    jupytext = pytest.importorskip("jupytext")
    from jupytext.config import find_jupytext_configuration_file, load_jupytext_configuration_file

    path = find_jupytext_configuration_file(str(ROOT / "notebooks"))
    assert path is not None and Path(path).parent == ROOT / "notebooks"
    config = load_jupytext_configuration_file(path)
    assert config.formats in ("ipynb,md:myst", ["ipynb,md:myst"])
    nb = jupytext.read(CHAPTERS[0])
    assert "mystnb" in nb.metadata  # myst-nb's settings in the header survive a save (the metadata filter)
    text = jupytext.writes(nb, fmt="md:myst", config=config)
    assert "jupytext_version" not in text and "mystnb:" in text.split("---", 2)[1]


@pytest.mark.parametrize("chapter", [p.name for p in CHAPTERS])
def test_a_chapter_saved_unchanged_is_byte_for_byte_the_same(chapter):
    """Saving a chapter from Lab without editing it leaves its .md as it was (no diff to commit)."""
    jupytext = pytest.importorskip("jupytext")
    from jupytext.config import load_jupytext_configuration_file

    config = load_jupytext_configuration_file(str(ROOT / "notebooks" / "jupytext.toml"))
    text = (ROOT / "notebooks" / chapter).read_text()
    assert jupytext.writes(jupytext.reads(text, fmt="md:myst"), fmt="md:myst", config=config) == text, (
        f"run: jupytext --to md:myst notebooks/{chapter}")


def test_the_book_reads_a_chapter_as_before():
    """The pairing config is jupytext's, not the chapter's: myst-nb reads the same header and cells."""
    spec = importlib.util.spec_from_file_location("executed", ROOT / "book" / "_ext" / "executed.py")
    executed = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(executed)
    nb = executed.read_chapter(CHAPTERS[0])
    assert "kernelspec" in nb.metadata and "formats" not in nb.metadata.get("jupytext", {})
    assert CHAPTERS[0] in executed.chapters(ROOT)


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("jupyterlab") is None,
                    reason="JupyterLab is not installed (make lab installs it; CI runs .ci/check_lab.py)")
def test_make_lab_serves_paired_chapters():
    """`make lab` starts JupyterLab; a chapter opened through the contents API saves back (.ci/check_lab.py)."""
    import sys

    proc = subprocess.run([sys.executable, str(ROOT / ".ci" / "check_lab.py")], cwd=ROOT, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "saved unchanged byte for byte" in proc.stdout
