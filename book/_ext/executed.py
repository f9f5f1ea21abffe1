"""The book's executed chapters, cached by what their outputs depend on.

Jupyter Book executes every chapter when it builds the book (myst-nb, with
``execute_notebooks: cache``). As a Sphinx extension, this module points
myst-nb's cache at ``_build/.jupyter_cache/<fingerprint>``, where the
fingerprint hashes everything the chapters' outputs are made from besides
their own code: the library, the committed results, the configuration, the
pinned versions, and the profile and thread count of the environment. Within
that folder, jupyter-cache finds a chapter by the hash of its code cells. A
change to the library or the results empties the cache, a change to one
chapter's code re-executes that chapter, and a change to prose only executes
nothing: the cache never shows outputs of older code.

Two things fill the cache before the build reads it:

- ``python book/_ext/executed.py --jobs N`` executes the chapters that are not
  in it, N at a time, longest first (the chapters are independent of each
  other); ``make book`` runs it before ``jupyter-book build``;
- the notebook tests (nbval, in ``make test``) store, through ``conftest.py``,
  the outputs of every chapter whose cells all passed, so a book built after
  the tests renders the outputs the tests checked instead of running every
  chapter a second time.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CACHE = Path("_build") / ".jupyter_cache"  # under the project's root
# What the chapters' outputs are made from, besides their own code (directories are walked; __pycache__ is
# skipped, and so are the chapters' sources and their generated .ipynb pairs: jupyter-cache hashes their code).
INPUTS = ("goalmap", "notebooks", "results", "_config.yml", "pyproject.toml", "constraints.txt")
SKIP_SUFFIXES = (".pyc", ".ipynb", ".md")
ENVIRONMENT = ("GOALMAP_PROFILE", "OMP_NUM_THREADS")


def _input_files(root: Path):
    for name in INPUTS:
        path = root / name
        if path.is_file():
            yield path
        elif path.is_dir():
            for p in sorted(path.rglob("*")):
                if (p.is_file() and "__pycache__" not in p.parts and ".ipynb_checkpoints" not in p.parts
                        and not p.name.endswith(SKIP_SUFFIXES)):
                    yield p


def fingerprint(root: Path = ROOT) -> str:
    """A hash of every input of the chapters' outputs (files and environment), 16 hex digits."""
    h = hashlib.sha256()
    for path in _input_files(root):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    for name in ENVIRONMENT:
        h.update(f"{name}={os.environ.get(name, '')}\0".encode())
    return h.hexdigest()[:16]


def cache_path(root: Path = ROOT) -> Path:
    """The jupyter-cache folder for the current inputs."""
    return root / CACHE / fingerprint(root)


def read_chapter(path: Path):
    """A chapter (a MyST text notebook) as myst-nb reads it for the build, so the cache's hashes match."""
    from myst_nb.core.read import read_myst_markdown_notebook
    from myst_parser.config.main import MdParserConfig

    return read_myst_markdown_notebook(path.read_text(), config=MdParserConfig(), add_source_map=True,
                                       path=str(path))


def chapters(root: Path = ROOT) -> list[Path]:
    """The pages of the table of contents that are notebooks (they have a kernel), in its order."""
    import yaml

    toc = yaml.safe_load((root / "_toc.yml").read_text())
    files = [toc["root"]]

    def walk(entries):
        for entry in entries or []:
            if "file" in entry:
                files.append(entry["file"])
            walk(entry.get("chapters")), walk(entry.get("sections"))

    for part in toc.get("parts", []):
        walk(part.get("chapters"))
    paths = [root / f"{f}.md" for f in files]
    return [p for p in paths if p.is_file() and "kernelspec" in read_chapter(p).metadata]


def store(cache_dir: Path, path: Path, notebook, seconds: float) -> None:
    """Put an executed chapter into the cache (under a lock: test workers store at the same time)."""
    from filelock import FileLock
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    cache_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(str(cache_dir) + ".lock"):
        get_cache(str(cache_dir)).cache_notebook_bundle(
            CacheBundleIn(notebook, str(path), data={"execution_seconds": seconds}),
            check_validity=False, overwrite=True)


def cached(cache_dir: Path) -> dict[str, float]:
    """The chapters in a cache: their hash key's source path and execution time."""
    from jupyter_cache import get_cache

    if not cache_dir.is_dir():
        return {}
    return {r.uri: r.data.get("execution_seconds", 0.0) for r in get_cache(str(cache_dir)).list_cache_records()}


def _missing(cache_dir: Path, paths: list[Path]) -> list[Path]:
    from jupyter_cache import get_cache

    if not cache_dir.is_dir():
        return list(paths)
    cache = get_cache(str(cache_dir))
    out = []
    for p in paths:
        try:
            cache.match_cache_notebook(read_chapter(p))
        except KeyError:
            out.append(p)
    return out


def _execute(path: Path, timeout: int):
    from jupyter_cache.executors.utils import single_nb_execution

    notebook = read_chapter(path)
    result = single_nb_execution(notebook, cwd=str(path.parent), timeout=timeout, allow_errors=False,
                                 meta_override=True)
    return path, notebook, result.time, (result.exc_string if result.err is not None else None)


def execute_missing(jobs: int = 2, timeout: int = 3600, root: Path = ROOT) -> int:
    """Execute the chapters missing from the current cache, ``jobs`` at a time; 1 if one failed."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm import tqdm

    cache_dir = cache_path(root)
    # Longest first, by the times this machine last took (kept with the caches of earlier inputs).
    previous = {}
    for record_dir in sorted((root / CACHE).glob("*"), key=lambda p: p.stat().st_mtime):
        if record_dir.is_dir():
            previous.update(cached(record_dir))
    for old in (root / CACHE).glob("*"):  # the caches of other inputs are never read again
        if not old.name.startswith(cache_dir.name):
            shutil.rmtree(old) if old.is_dir() else old.unlink()
    todo = _missing(cache_dir, chapters(root))
    print(f"{len(todo)} chapters to execute into {cache_dir.relative_to(root)}", flush=True)
    if not todo:
        return 0
    todo.sort(key=lambda p: -previous.get(str(p), 0.0))
    failed, busy = 0, 0.0
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(_execute, p, timeout) for p in todo]
        for future in tqdm(as_completed(futures), total=len(futures), desc="chapters", file=sys.stdout):
            path, notebook, seconds, error = future.result()
            name, busy = path.relative_to(root), busy + seconds
            if error is None:
                store(cache_dir, path, notebook, seconds)
                tqdm.write(f"{name}: executed in {seconds:.1f} s")
            else:
                failed += 1
                tqdm.write(f"{name}: FAILED after {seconds:.1f} s\n{error}")
    wall = time.perf_counter() - t0
    print(f"{len(todo)} chapters in {wall:.0f} s of wall clock ({busy:.0f} s of execution, {busy / wall:.2f}x "
          f"with {jobs} at once), {failed} failed")
    return 1 if failed else 0


def _use_cache(app, config):
    config.nb_execution_mode = "cache"
    config.nb_execution_cache_path = str(cache_path(Path(app.srcdir).resolve()))


def setup(app):
    app.connect("config-inited", _use_cache)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The cores this process may use (`nproc` would say 1: it obeys OMP_NUM_THREADS, which the Makefile sets).
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    parser.add_argument("--jobs", type=int, default=cores, help="chapters executed at once (default: one per core)")
    parser.add_argument("--timeout", type=int, default=3600, help="seconds a cell may take")
    sys.exit(execute_missing(jobs=parser.parse_args().jobs, timeout=parser.parse_args().timeout))
