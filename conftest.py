"""Shared by the unit tests and the notebooks run by nbval.

Under pytest-xdist (``make test`` runs ``-n auto --dist loadgroup``), every
cell of one notebook must run in one kernel, in order: the cells of a
notebook are put in one group, which xdist keeps on one worker. Unit tests
are spread one by one.

A chapter whose cells all passed is stored, with the outputs nbval saw, in
the book's cache of executed chapters (``book/_ext/executed.py``), so the book
built next renders what the tests ran rather than running it again.
"""

import importlib
import sys
from pathlib import Path

import pytest

_CELLS: dict[str, int] = {}  # notebook path -> its number of code cells
_RAN: dict[str, dict[int, tuple]] = {}  # notebook path -> cell number -> (passed, outputs, seconds, source)


def _notebook(item) -> str | None:
    path = item.nodeid.split("::")[0]
    return path if path.endswith(".ipynb") else None


def pytest_collection_modifyitems(items):
    for item in items:
        path = _notebook(item)
        if path is not None:
            item.add_marker(pytest.mark.xdist_group(path))
            _CELLS[str(item.path)] = _CELLS.get(str(item.path), 0) + 1


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if _notebook(item) is not None and hasattr(item, "cell_num") and report.when == "call":
        outputs = getattr(item, "test_outputs", None)
        _RAN.setdefault(str(item.path), {})[item.cell_num] = (report.passed and outputs is not None,
                                                              outputs, call.duration, item.cell.source)


def _book_cache():
    """``book/_ext/executed.py``, imported by name as Sphinx and its tests import it."""
    folder = str(Path(__file__).parent / "book" / "_ext")
    if folder not in sys.path:
        sys.path.insert(0, folder)
    return importlib.import_module("executed")


def pytest_sessionfinish(session):
    done = [p for p, cells in _RAN.items() if len(cells) == _CELLS.get(p) and all(c[0] for c in cells.values())]
    if not done:
        return
    executed = _book_cache()
    chapters = {p.with_suffix(""): p for p in executed.chapters()}
    cache_dir = executed.cache_path()
    for path in done:
        source = chapters.get(Path(path).with_suffix(""))
        if source is None:
            continue
        notebook = executed.read_chapter(source)
        code = [c for c in notebook.cells if c.cell_type == "code"]
        ran = _RAN[path]
        if len(code) != len(ran) or any(cell.source != ran[k][3] for k, cell in enumerate(code)):
            continue  # not the chapter the tests ran
        for k, cell in enumerate(code):
            cell.outputs = ran[k][1]
        executed.store(cache_dir, source, notebook, sum(c[2] for c in ran.values()))
