"""Tables as text: Markdown for the book, aligned plain text for the command line."""

from __future__ import annotations


def markdown_table(header, rows) -> str:
    """A Markdown table (for ``IPython.display.Markdown``) from a header and rows of cells."""
    header = [str(h) for h in header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [str(c) for c in r]
        if len(cells) != len(header):
            raise ValueError(f"every row must have {len(header)} cells, got {len(cells)}: {cells}")
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def text_table(header, rows) -> str:
    """A plain-text table with aligned columns."""
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]

    def line(cells):
        return "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])
