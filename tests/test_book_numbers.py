"""The numbers in the prose of the results pages come from results/summary.json, never typed by hand."""

import json
import re

import pytest

from goalmap.experiments import PROJECT_ROOT
from goalmap.report import report

#: (page, the sections whose prose cites results; None: the whole page).
PAGES = [("book/reproduction.md", None)] + [
    (f"notebooks/{name}.md", "## What it shows") for name in
    ("06_data_efficiency", "07_instruction_swap", "08_action_swap", "09_noise_ablation")]
HAND_TYPED = re.compile(r"(?<![\w.])(\d+\.\d+|\d{1,3}(?:,\d{3})+|\d+%|\d{2,})(?![\w.]*k\b)(?!\w)")


def _prose(text: str, section: str | None) -> str:
    """The Markdown prose of ``text`` (of one section), without code, math, roles or inline code."""
    if section is not None:
        start = text.index(section)
        end = text.find("\n## ", start + len(section))
        text = text[start:end if end > 0 else None]
    text = re.sub(r"\A---\n.*?\n---\n", " ", text, flags=re.S)  # the front matter
    text = re.sub(r"```.*?```", " ", text, flags=re.S)  # code cells and directives
    text = text.replace("95%", " ")  # the level of every interval, a convention, not a result
    text = re.sub(r"\$\$.*?\$\$|\$[^$\n]*\$", " ", text, flags=re.S)  # math
    text = re.sub(r"\{[\w:-]+\}`[^`]*`", " ", text)  # roles: {glue:text}`...`, {doc}`...`, {cite}`...`
    text = re.sub(r"`[^`]*`", " ", text)  # inline code
    return re.sub(r"\]\([^)]*\)", "]", text)  # link targets


@pytest.mark.parametrize("page,section", PAGES)
def test_no_result_is_typed_by_hand(page, section):
    prose = _prose((PROJECT_ROOT / page).read_text(), section)
    found = [m.group(0) for m in HAND_TYPED.finditer(prose)]
    assert not found, f"{page}: numbers typed by hand in the prose (glue them from the results): {found}"


@pytest.mark.parametrize("page,section", PAGES)
def test_every_cited_number_is_in_the_summary(page, section):
    numbers = report.page_numbers(json.loads((PROJECT_ROOT / "results" / report.SUMMARY_FILE).read_text()))
    text = (PROJECT_ROOT / page).read_text()
    cited = re.findall(r"\{glue:text\}`([^`]+)`", text if section is None else text[text.index(section):])
    assert cited, f"{page} cites no number"
    # glued by the page's own code (a protocol's constants; f-string names match any value of their fields)
    on_page = [re.sub(r"\\\{[^}]*\\\}", ".+", re.escape(name)) for name in re.findall(r'glue\(f?"([^"]+)"', text)]
    missing = sorted(n for n in set(cited) - set(numbers) if not any(re.fullmatch(p, n) for p in on_page))
    assert not missing, f"{page} cites numbers that results/summary.json does not give: {missing}"


def test_the_lint_finds_typed_numbers():
    assert HAND_TYPED.findall(_prose("BC needs 58 to 327 steps, 0.19 against 0.58, 12%, 5,000.", None)) == [
        "58", "327", "0.19", "0.58", "12%", "5,000"]
    assert HAND_TYPED.findall(_prose("after 100k steps, claim 2 (a), $0.18$, {glue:text}`x-0.5`", None)) == []
