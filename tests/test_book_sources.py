"""The book's listings of library code point at code that exists (a moved function or a changed line fails here,
not in the build)."""

import ast
import re

import pytest

from goalmap.experiments import PROJECT_ROOT

PAGES = sorted(PROJECT_ROOT.glob("notebooks/*.md")) + sorted(PROJECT_ROOT.glob("book/*.md"))
INCLUDE = re.compile(r"```\{literalinclude\} (\S+)\n((?::[\w-]+:.*\n)*)")


def _objects(path):
    """Dotted names of the classes, functions and methods defined in ``path``."""
    out = set()

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                out.add(prefix + child.name)
                walk(child, prefix + child.name + ".")

    walk(ast.parse(path.read_text()), "")
    return out


LISTINGS = [(page, m.group(1), re.search(r":pyobject: (\S+)", m.group(2)), m.group(2))
            for page in PAGES for m in INCLUDE.finditer(page.read_text())]


def _source(path, dotted):
    """The source of the class or function ``dotted`` of ``path`` (Sphinx's ``:pyobject:``)."""
    text = path.read_text()
    node = ast.parse(text)
    for name in dotted.split("."):
        node = next(c for c in ast.iter_child_nodes(node)
                    if isinstance(c, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and c.name == name)
    return ast.get_source_segment(text, node, padded=True)


@pytest.mark.parametrize("page,target,obj,options", LISTINGS, ids=[f"{p.name}:{t}" for p, t, *_ in LISTINGS])
def test_every_listing_exists(page, target, obj, options):
    path = (page.parent / target).resolve()
    assert path.is_file(), f"{page.name} lists {target}, which does not exist"
    if obj is not None:
        assert obj.group(1) in _objects(path), f"{page.name} lists {obj.group(1)}, not defined in {target}"
    text = path.read_text() if obj is None else _source(path, obj.group(1))
    at = 0
    for option in ("start-after", "start-at", "end-before", "end-at"):  # the order Sphinx reads them in
        found = re.search(rf"^:{option}: (.*)$", options, flags=re.M)
        if found:
            pattern = found.group(1).strip().strip('"')
            where = text.find(pattern, at)
            assert where >= 0, f"{page.name}: the {option} pattern {pattern!r} is not in the listing of {target}"
            at = where
