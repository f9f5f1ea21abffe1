"""Each executed chapter offered for download as a notebook, outputs included.

myst-nb writes every notebook page it renders, with the outputs the page
shows (executed for this build or taken from the cache of
``book/_ext/executed.py``), to ``_build/jupyter_execute/<page>.ipynb``.
sphinx-book-theme's download button offers a page's ``.ipynb`` beside its
source (``.md``) only when the page's context names one (``ipynb_source``),
and the theme names one itself only on a page with a launch button, which
this book does not have (``book/intro.md`` says why). As a Sphinx extension,
this module copies each such notebook into the HTML's ``_sources`` folder,
where the button's link points, and names it in the page's context.
"""

from __future__ import annotations

from pathlib import Path


def executed_notebook(app, pagename: str) -> Path | None:
    """The notebook myst-nb wrote for ``pagename`` in this build, or None (a page that is not a notebook)."""
    config = getattr(app.env, "mystnb_config", None)
    if config is None or not config.output_folder:
        return None
    path = Path(config.output_folder) / f"{pagename}.ipynb"
    return path if path.is_file() else None


def offer_notebook(app, pagename, templatename, context, doctree) -> None:
    """Put the page's executed notebook under ``_sources`` and let the download button offer it."""
    import nbformat

    source = executed_notebook(app, pagename)
    if source is None or not str(context.get("page_source_suffix") or ""):
        return
    notebook = nbformat.read(source, as_version=4)
    notebook.metadata.pop("source_map", None)  # myst-nb's map of cells to lines of the .md: not the reader's
    target = Path(app.outdir) / "_sources" / f"{pagename}.ipynb"
    target.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(notebook, target)
    context["ipynb_source"] = f"{pagename}.ipynb"


def setup(app):
    # Before the theme builds its header buttons (priority 501).
    app.connect("html-page-context", offer_notebook, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
