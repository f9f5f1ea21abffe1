"""The book's cache of executed chapters (book/_ext/executed.py): keyed by every input of their outputs."""

import importlib
import sys
from pathlib import Path

import pytest

from book_chapter import CHAPTER  # tests/book_chapter.py

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def executed():
    if str(ROOT / "book" / "_ext") not in sys.path:  # importable by name, as Sphinx imports it: the executor's
        sys.path.insert(0, str(ROOT / "book" / "_ext"))  # worker processes import its functions by name
    return importlib.import_module("executed")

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


def test_make_book_executes_the_missing_chapters_once_and_reports_a_failure(executed, project, capsys):
    (project / "notebooks" / "02_b.md").write_text(CHAPTER.replace("print(1 + 1)", "raise ValueError('broken')"))
    toc = project / "_toc.yml"
    toc.write_text(toc.read_text() + "      - file: notebooks/02_b\n")
    assert executed.execute_missing(jobs=2, root=project) == 1  # the broken chapter fails the command
    cache_dir = executed.cache_path(project)
    assert set(executed.cached(cache_dir)) == {str(project / "notebooks" / "01_a.md")}
    out = capsys.readouterr().out
    assert "2 chapters to execute" in out and "notebooks/02_b.md: FAILED" in out and "ValueError" in out
    from jupyter_cache import get_cache

    record = get_cache(str(cache_dir)).list_cache_records()[0]
    cells = get_cache(str(cache_dir)).get_cache_bundle(record.pk).nb.cells
    assert [o["text"] for c in cells if c.cell_type == "code" for o in c.outputs] == ["2\n"]
    (project / "notebooks" / "02_b.md").unlink()
    toc.write_text(toc.read_text().replace("      - file: notebooks/02_b\n", ""))
    assert executed.execute_missing(jobs=2, root=project) == 0
    assert "0 chapters to execute" in capsys.readouterr().out
