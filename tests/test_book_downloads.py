"""The built book offers each executed chapter as an .ipynb (book/_ext/downloads.py), and says why it has no
launch buttons."""

import importlib
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from book_chapter import CHAPTER  # tests/book_chapter.py

ROOT = Path(__file__).resolve().parents[1]
CONFIG = yaml.safe_load((ROOT / "_config.yml").read_text())


@pytest.fixture(scope="module")
def downloads():
    if str(ROOT / "book" / "_ext") not in sys.path:  # importable by name, as Sphinx imports it
        sys.path.insert(0, str(ROOT / "book" / "_ext"))
    return importlib.import_module("downloads")


def test_the_book_loads_the_extension_and_keeps_the_download_button():
    assert CONFIG["sphinx"]["local_extensions"]["downloads"] == "book/_ext"
    theme = CONFIG["sphinx"]["config"].get("html_theme_options", {})
    assert theme.get("use_download_button", True) is not False  # the theme's default: on
    assert "launch_buttons" not in CONFIG  # none configured: the reader is told why, in the book itself
    intro = " ".join((ROOT / "book" / "intro.md").read_text().split())
    assert "no button to open a chapter in Binder or Colab" in intro and "`.ipynb`" in intro


def test_an_executed_notebook_is_put_where_the_download_button_points(downloads, tmp_path):
    import nbformat

    executed = tmp_path / "_build" / "jupyter_execute"
    (executed / "notebooks").mkdir(parents=True)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(2)", outputs=[
        nbformat.v4.new_output("stream", name="stdout", text="2\n")])])
    nb.metadata["source_map"] = [10]
    nbformat.write(nb, executed / "notebooks" / "01_a.ipynb")
    outdir = tmp_path / "_build" / "html"
    app = SimpleNamespace(outdir=str(outdir), env=SimpleNamespace(mystnb_config=SimpleNamespace(
        output_folder=str(executed))))
    context = {"page_source_suffix": ".md"}
    downloads.offer_notebook(app, "notebooks/01_a", "page.html", context, None)
    assert context["ipynb_source"] == "notebooks/01_a.ipynb"
    copy = nbformat.read(outdir / "_sources" / "notebooks" / "01_a.ipynb", as_version=4)
    assert copy.cells[0].outputs[0]["text"] == "2\n" and "source_map" not in copy.metadata
    prose = {"page_source_suffix": ".md"}  # a page that is no notebook: no .ipynb offered
    downloads.offer_notebook(app, "book/intro", "page.html", prose, None)
    assert "ipynb_source" not in prose

@pytest.mark.slow
@pytest.mark.skipif(shutil.which("jupyter-book", path=str(Path(sys.executable).parent)) is None,
                    reason="Jupyter Book is not installed (the [book] extra)")
def test_a_built_book_offers_the_executed_chapter(tmp_path):
    """A book of one chapter, built as the book is (its configuration, extensions, -W): the chapter's page
    links its executed .ipynb."""
    import nbformat

    (tmp_path / "book" / "_ext").mkdir(parents=True)
    for ext in CONFIG["sphinx"]["local_extensions"]:
        shutil.copy(ROOT / "book" / "_ext" / f"{ext}.py", tmp_path / "book" / "_ext")
    (tmp_path / "book" / "intro.md").write_text("# Intro\n")
    (tmp_path / "notebooks").mkdir()
    (tmp_path / "notebooks" / "01_a.md").write_text(CHAPTER)
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: book/intro\nparts:\n  - caption: A\n    chapters:\n"
                                       "      - file: notebooks/01_a\n")
    for name in (CONFIG["html"]["favicon"], *CONFIG["bibtex_bibfiles"]):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    shutil.copy(ROOT / "_config.yml", tmp_path / "_config.yml")
    build = subprocess.run([str(Path(sys.executable).parent / "jupyter-book"), "build", str(tmp_path), "-W"],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    html = tmp_path / "_build" / "html"
    page = (html / "notebooks" / "01_a.html").read_text()
    assert "download-notebook-button" in page and "_sources/notebooks/01_a.ipynb" in page
    notebook = nbformat.read(html / "_sources" / "notebooks" / "01_a.ipynb", as_version=4)
    assert notebook.cells[-1].outputs[0]["text"] == "2\n"  # executed
    assert "download-notebook-button" not in (html / "book" / "intro.html").read_text()  # prose: its .md only
