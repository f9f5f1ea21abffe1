"""The book's shared look: one colour and one label per method, used by every figure, and how figures are saved."""

from __future__ import annotations

from goalmap.envs.drawing import ARENA_COLORS, instruction_colors
from goalmap.method.variants import VARIANTS

__all__ = ["ARENA_COLORS", "METHOD_COLORS", "METHOD_LABELS", "VARIANT_COLORS", "instruction_colors", "method_color", "method_label",
           "save_figure"]

#: One colour per method, the same in every figure of the book (tab10 entries).
METHOD_COLORS = {
    "ours": "#1f77b4",  # tab:blue
    "ppo": "#ff7f0e",  # tab:orange
    "bc": "#2ca02c",  # tab:green
    "random": "#7f7f7f",  # tab:gray
}
#: Variants of a method in shades of its colour, where no record of :mod:`goalmap.method.variants` gives one
#: (those records, E4's noise levels and T1's goal spaces, carry their own colour and label).
VARIANT_COLORS = {# the cheaper fits of experiment C1 (goalmap.experiments.catalog.cheap_follower)
                  "ours-warm": "#bcbd22", "ours-warm-short": "#ff9896", "ours-default": "#08306b",
                  "ours-default-warm-short": "#c5b0d5", "ours-default-short": "#98df8a",
                  # PPO with several environments side by side (experiment C2)
                  "ppo-8envs": "#8c4a00", "ppo-tuned": "#d62728", "ppo-tuned-8envs": "#f7b6d2",
                  # PPO's settings of experiment P1 (goalmap.experiments.catalog.ppo_tuning), in oranges and browns
                  "ppo-lr-x3": "#e6550d", "ppo-lr-div3": "#fdae6b", "ppo-nsteps-div4": "#a63603",
                  "ppo-ent0.01": "#fdd0a2", "ppo-lr-x3-nsteps-div4": "#7f2704"}

#: One label per method, the same in every figure and table of the book.
METHOD_LABELS = {"ours": "ours", "ppo": "PPO", "bc": "BC", "random": "random",
                 "ours-warm": "ours, warm starts", "ours-warm-short": "ours, warm starts, shorter fits",
                 "ours-default": "ours, defaults now (E1's)",
                 "ours-default-warm-short": "ours, defaults now, warm starts, shorter fits",
                 "ours-default-short": "ours, defaults now, shorter fits",
                 "ppo-8envs": "PPO, 8 environments", "ppo-tuned": "PPO, P1's pick (E1's)",
                 "ppo-tuned-8envs": "PPO, P1's pick, 8 environments",
                 "ppo-lr-x3": "PPO, learning rate x3", "ppo-lr-div3": "PPO, learning rate /3",
                 "ppo-nsteps-div4": "PPO, steps per update /4", "ppo-ent0.01": "PPO, entropy bonus 0.01",
                 "ppo-lr-x3-nsteps-div4": "PPO, learning rate x3, steps per update /4"}


def method_color(method: str):
    """The colour of a method: its variant record's (:mod:`goalmap.method.variants`), else
    :data:`VARIANT_COLORS` or :data:`METHOD_COLORS`; another variant ``ours-...`` takes ours'."""
    record = VARIANTS.get(method)
    if record is not None:
        return record.color or METHOD_COLORS["ours"]
    return VARIANT_COLORS.get(method) or METHOD_COLORS.get(method.split("-")[0], "#7f7f7f")


def method_label(method: str) -> str:
    """The label of a method: its variant record's (``ours-sigma0.5`` -> ``ours, sigma = 0.5``), else
    :data:`METHOD_LABELS`' (``ppo`` -> ``PPO``), else its name."""
    record = VARIANTS.get(method)
    if record is not None:
        return record.label
    return METHOD_LABELS.get(method, method)


def save_figure(fig, save_to=None):
    """Write ``fig`` to ``save_to`` + ``.png`` and ``.svg`` (``save_to`` a path without suffix; ``None``:
    nothing) and return it."""
    if save_to is not None:
        from pathlib import Path

        save_to = Path(save_to)
        save_to.parent.mkdir(parents=True, exist_ok=True)
        for suffix in (".png", ".svg"):
            fig.savefig(save_to.with_suffix(suffix), dpi=120)
    return fig


# -- legibility: every PNG of the book records the size of its smallest text --------------------------------

#: PNG text keys of a figure's smallest text (points), its dpi, and that text, read by the book's browser check.
TEXT_KEYS = ("goalmap:smallest-text-pt", "goalmap:dpi", "goalmap:smallest-text")


def drawn_text_sizes(fig) -> list[tuple[float, str]]:
    """``(size in points, text)`` of every text ``fig`` draws (visible, not empty), smallest first."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    seen, draw = [], Text.draw

    def recording(self, renderer):
        if self.get_visible() and self.get_text().strip():
            seen.append((float(self.get_fontsize()), self.get_text().strip()))
        return draw(self, renderer)

    Text.draw = recording
    try:
        canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
        canvas.draw()
    finally:
        Text.draw = draw
    return sorted(set(seen))


def record_text_sizes() -> None:
    """From now on, every figure printed as a PNG (the notebooks' inline figures) records its smallest text.

    The record is three PNG text chunks (:data:`TEXT_KEYS`): the smallest
    text's size in points, the figure's dpi, and the text itself. The book's
    browser check (``.ci/browse_book.py``) reads them and computes the size in
    pixels at which the reader sees that text, beside the body text's. Once
    per process; the chapters call it in their first cell
    (:func:`goalmap.report.chapter.book_style` for chapters 6 to 9).
    """
    import os

    from matplotlib.backend_bases import FigureCanvasBase

    if getattr(FigureCanvasBase.print_figure, "_records_text", False):
        return
    plain = FigureCanvasBase.print_figure

    def print_figure(self, filename, *args, **kwargs):
        named = isinstance(filename, (str, os.PathLike))
        fmt = kwargs.get("format") or (os.fspath(filename).rsplit(".", 1)[-1] if named else None)
        if (fmt or "").lower() == "png":
            sizes = drawn_text_sizes(self.figure)
            if sizes:
                dpi = kwargs.get("dpi") or self.figure.dpi
                dpi = self.figure.dpi if dpi == "figure" else dpi
                size, text = sizes[0]
                kwargs["metadata"] = {**(kwargs.get("metadata") or {}), TEXT_KEYS[0]: f"{size:g}",
                                      TEXT_KEYS[1]: f"{float(dpi):g}",
                                      TEXT_KEYS[2]: text[:60].encode("ascii", "replace").decode()}
        return plain(self, filename, *args, **kwargs)

    print_figure._records_text = True
    FigureCanvasBase.print_figure = print_figure


def smallest_text_px(png: bytes, shown_width: float) -> tuple[float, str] | None:
    """The smallest text of a PNG written under :func:`record_text_sizes`, in pixels as shown ``shown_width``
    pixels wide, and that text; ``None`` for a PNG without the record."""
    import io

    from PIL import Image

    image = Image.open(io.BytesIO(png))
    text = getattr(image, "text", {}) or {}
    if TEXT_KEYS[0] not in text:
        return None
    scale = min(1.0, shown_width / image.width)
    return float(text[TEXT_KEYS[0]]) / 72 * float(text[TEXT_KEYS[1]]) * scale, text.get(TEXT_KEYS[2], "")


#: The book's main column at 1280 px, in inches at the inline figures' 100 dpi: a figure this wide or
#: narrower is shown at its own size, so a text of BOOK_TEXT_PT points is as large as the body text (16 px).
BOOK_WIDTH_IN = 6.7
BOOK_TEXT_PT = 12.0


def use_book_style() -> None:
    """The book's figures: text as large as the body text at the column's width, and a record of it.

    Sets Matplotlib's defaults so that a figure :data:`BOOK_WIDTH_IN` inches
    wide (the main column; ``figure.figsize``'s default) shows every text at
    :data:`BOOK_TEXT_PT` points or more, which the page shows at the body
    text's size, and calls :func:`record_text_sizes` so that the book's browser
    check can hold every figure to it. A figure drawn wider is shrunk to the
    column, and its text with it: draw it at most this wide (more rows, fewer
    columns). The chapters call this in their first cell.
    """
    import matplotlib as mpl

    mpl.rcParams.update({
        "figure.figsize": (BOOK_WIDTH_IN, 4.2), "figure.dpi": 100, "font.size": BOOK_TEXT_PT,
        "axes.titlesize": BOOK_TEXT_PT, "axes.labelsize": BOOK_TEXT_PT, "xtick.labelsize": BOOK_TEXT_PT,
        "ytick.labelsize": BOOK_TEXT_PT, "legend.fontsize": BOOK_TEXT_PT, "legend.title_fontsize": BOOK_TEXT_PT,
        "figure.titlesize": BOOK_TEXT_PT + 1, "figure.labelsize": BOOK_TEXT_PT,
    })
    record_text_sizes()
