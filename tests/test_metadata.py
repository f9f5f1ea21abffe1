"""The package's metadata: license, classifiers, URLs, type hints, files a user expects; a build with no
deprecation warning."""

import shutil
import subprocess
import sys
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_files_a_user_expects_exist():
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert (ROOT / "goalmap" / "py.typed").is_file()
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert changelog.startswith("# Changelog") and "## 0.1.0" in changelog
    import yaml

    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    from goalmap.core.version import __version__

    assert citation["cff-version"] == "1.2.0" and citation["version"] == __version__
    assert citation["license"] == "MIT" and citation["preferred-citation"]["url"].startswith("https://openreview.net/")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel built from a copy of the project (no build artefact lands in the checkout); its build's output."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "goalmap", src / "goalmap", ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path_factory.mktemp("dist")
    code = ("import sys, warnings; warnings.simplefilter('always'); from setuptools import build_meta; "
            "print(build_meta.build_wheel(sys.argv[1]))")
    proc = subprocess.run([sys.executable, "-c", code, str(out)], cwd=src, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out / proc.stdout.strip().splitlines()[-1], proc.stdout + proc.stderr


def test_the_build_emits_no_deprecation_warning(wheel):
    _, log = wheel
    assert "eprecat" not in log, log  # setuptools' SetuptoolsDeprecationWarning, e.g. a license as a TOML table


def test_the_wheel_metadata(wheel):
    path, _ = wheel
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        meta_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
        meta = Parser().parsestr(z.read(meta_name).decode())
    assert "goalmap/py.typed" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    assert meta["License-Expression"] == "MIT"
    classifiers = meta.get_all("Classifier")
    assert "Programming Language :: Python :: 3.11" in classifiers and "Typing :: Typed" in classifiers
    assert not any(c.startswith("License ::") for c in classifiers)  # the SPDX expression says it
    urls = dict(u.split(", ", 1) for u in meta.get_all("Project-URL"))
    assert urls["Paper"].startswith("https://openreview.net/")


def test_the_readme_gives_the_light_install_and_names_every_extra():
    import tomllib

    readme = (ROOT / "README.md").read_text()
    setup = readme.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    assert "pip install -e .  " in setup and "pip install -e '.[language]'" in setup
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for extra in extras:
        assert f"- `{extra}`: " in setup, extra


def test_no_install_hint_names_an_index_that_does_not_serve_goalmap():
    """goalmap is installed from a clone (`pip install -e '.[extra]'`): no index serves `goalmap[extra]`."""
    texts = [*(ROOT / "goalmap").rglob("*.py"), ROOT / "README.md", *(ROOT / "book").glob("*.md"),
             *(ROOT / "notebooks").glob("*.md")]
    assert not [p.relative_to(ROOT) for p in texts if "goalmap[" in p.read_text()]
