"""The book's cache of executed chapters (book/_ext/executed.py): keyed by every input of their outputs."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def executed():
    spec = importlib.util.spec_from_file_location("_executed_under_test", ROOT / "book" / "_ext" / "executed.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CHAPTER = """---
jupytext:
  text_representation:
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

# A chapter

```{code-cell} ipython3
print(1 + 1)
```
"""


@pytest.fixture
def project(tmp_path):
    (tmp_path / "goalmap").mkdir()
    (tmp_path / "goalmap" / "core.py").write_text("X = 1\n")
    (tmp_path / "notebooks").mkdir()
    (tmp_path / "notebooks" / "01_a.md").write_text(CHAPTER)
    (tmp_path / "book").mkdir()
    (tmp_path / "book" / "intro.md").write_text("# Intro\n")
    (tmp_path / "book" / "page.md").write_text("# Prose only\n")
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: book/intro\nparts:\n  - caption: A\n    chapters:\n"
                                       "      - file: notebooks/01_a\n      - file: book/page\n")
    return tmp_path


def test_the_fingerprint_follows_every_input_and_nothing_else(executed, project, monkeypatch):
    monkeypatch.setenv("GOALMAP_PROFILE", "quick")
    first = executed.fingerprint(project)
    assert executed.fingerprint(project) == first
    (project / "notebooks" / "01_a.ipynb").write_text("{}")  # generated pairs, outputs and caches: not inputs
    (project / "goalmap" / "__pycache__").mkdir()
    (project / "goalmap" / "__pycache__" / "core.cpython-311.pyc").write_bytes(b"\0")
    (project / "_build").mkdir()
    (project / "_build" / "figure.png").write_bytes(b"\0")
    assert executed.fingerprint(project) == first
    chapter = project / "notebooks" / "01_a.md"  # a chapter's code is hashed by jupyter-cache, not here
    chapter.write_text(chapter.read_text().replace("# A chapter", "# A chapter, retitled"))
    assert executed.fingerprint(project) == first
    (project / "goalmap" / "core.py").write_text("X = 2\n")
    second = executed.fingerprint(project)
    assert second != first
    (project / "results").mkdir()
    (project / "results" / "run.json").write_text("{}")
    third = executed.fingerprint(project)
    assert third != second
    monkeypatch.setenv("GOALMAP_PROFILE", "full")
    assert executed.fingerprint(project) != third
    assert executed.cache_path(project).parent == project / "_build" / ".jupyter_cache"


def test_the_chapters_are_the_toc_pages_with_a_kernel(executed, project):
    assert executed.chapters(project) == [project / "notebooks" / "01_a.md"]


def test_an_executed_chapter_is_found_again_and_one_whose_code_changed_is_not(executed, project):
    cache_dir = executed.cache_path(project)
    path = project / "notebooks" / "01_a.md"
    assert executed._missing(cache_dir, [path]) == [path]
    notebook = executed.read_chapter(path)
    notebook.cells[0].outputs = [{"output_type": "stream", "name": "stdout", "text": "2\n"}]
    executed.store(cache_dir, path, notebook, 0.5)
    assert executed._missing(cache_dir, [path]) == []
    assert executed.cached(cache_dir) == {str(path): 0.5}
    path.write_text(CHAPTER.replace("# A chapter", "# Prose changed"))
    assert executed._missing(cache_dir, [path]) == []
    path.write_text(CHAPTER.replace("1 + 1", "1 + 2"))
    assert executed._missing(cache_dir, [path]) == [path]
