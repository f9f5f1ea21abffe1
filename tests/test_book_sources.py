"""The book's listings of library code point at code that exists (a moved function fails here, not in the build)."""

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


LISTINGS = [(page, m.group(1), re.search(r":pyobject: (\S+)", m.group(2)))
            for page in PAGES for m in INCLUDE.finditer(page.read_text())]


@pytest.mark.parametrize("page,target,obj", LISTINGS, ids=[f"{p.name}:{t}" for p, t, _ in LISTINGS])
def test_every_listing_exists(page, target, obj):
    path = (page.parent / target).resolve()
    assert path.is_file(), f"{page.name} lists {target}, which does not exist"
    if obj is not None:
        assert obj.group(1) in _objects(path), f"{page.name} lists {obj.group(1)}, not defined in {target}"
