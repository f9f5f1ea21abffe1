"""The library's layers: every import points downward, there is no cycle, and no module is too long.

Every ``import`` of every module of ``goalmap/`` is read from its source
(those inside functions too), so an import that only runs late cannot hide
a cycle. The layers, lowest first:

data types and utilities -> environments -> demonstrators -> language -> tasks -> profiles
-> the method -> baselines -> experiments -> plots -> report, chapters and CLI.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "goalmap"

#: Layer of each module (a module's dotted name, or a package prefix ending in "."), lowest first.
LAYERS = [
    ("data types and utilities", {"goalmap.checks", "goalmap.io", "goalmap.boxes", "goalmap.tables",
                                  "goalmap.metrics", "goalmap.trajectories", "goalmap.policies",
                                  "goalmap.threads", "goalmap.timing", "goalmap.version", "goalmap.fit_cache"}),
    ("environments", {"goalmap.envs", "goalmap.envs."}),
    ("demonstrators", {"goalmap.demonstrators"}),
    ("language", {"goalmap.language", "goalmap.language."}),  # English instructions: tasks import it (lazily)
    ("tasks", {"goalmap.tasks"}),
    ("profiles", {"goalmap.profiles"}),
    ("the method", {"goalmap.exploration", "goalmap.buffer", "goalmap.gsp", "goalmap.encoders", "goalmap.keypoints",
                    "goalmap.distance", "goalmap.goal_index", "goalmap.cem", "goalmap.follower", "goalmap.follower_config", "goalmap.goal_spaces",
                    "goalmap.analysis"}),
    ("baselines", {"goalmap.baselines", "goalmap.baselines."}),
    ("experiments", {"goalmap.experiments", "goalmap.experiments.registry", "goalmap.experiments.runner",
                     "goalmap.experiments.summary", "goalmap.experiments.definitions",
                     "goalmap.experiments.results", "goalmap.experiments.trajectory_goals",
                     "goalmap.experiments.cost", "goalmap.experiments.cheap_follower",
                     "goalmap.experiments.cheap_ppo", "goalmap.experiments.demo_efficiency",
                     "goalmap.experiments.judging", "goalmap.experiments.claims", "goalmap.experiments.ppo_tuning",
                     "goalmap.experiments.robustness", "goalmap.experiments.backends",
                     "goalmap.experiments.language", "goalmap.experiments.other_layout",
                     "goalmap.experiments.fits"}),
    ("plots", {"goalmap.plots", "goalmap.plots."}),
    ("report, chapters and CLI", {"goalmap.experiments.report", "goalmap.experiments.chapter", "goalmap.cli",
                                  "goalmap.say", "goalmap", "goalmap.__main__"}),
]


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def layer_of(name: str) -> int:
    best, best_len = None, -1
    for i, (_, members) in enumerate(LAYERS):
        for m in members:
            hit = name == m if not m.endswith(".") else name.startswith(m)
            if hit and len(m) > best_len:
                best, best_len = i, len(m)
    if best is None:
        raise AssertionError(f"module {name} has no layer in tests/test_layers.py: add it to LAYERS")
    return best


def imports_of(name: str) -> set:
    """The goalmap modules ``name`` imports, anywhere in its source (``from x import y`` counts x,
    and x.y when that is a module)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            # ``from x import m`` depends on the module x.m if there is one, else on x itself
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for t in targets:
            if t in MODULES and t != name:
                out.add(t)
    return out


GRAPH = {name: imports_of(name) for name in MODULES}


def test_every_module_has_a_layer():
    for name in MODULES:
        layer_of(name)


def _is_package_of(a: str, b: str) -> bool:
    """``a`` is a package and ``b`` one of its modules (a package's ``__init__`` re-exports its own)."""
    return b.startswith(a + ".")


def test_imports_point_downward():
    wrong = []
    for name, deps in GRAPH.items():
        for dep in deps:
            if _is_package_of(name, dep):
                continue
            if layer_of(dep) > layer_of(name):
                wrong.append(f"{name} ({LAYERS[layer_of(name)][0]}) imports {dep} ({LAYERS[layer_of(dep)][0]})")
    assert not wrong, "imports that point upward:\n" + "\n".join(sorted(wrong))


def test_environments_import_nothing_above_them():
    envs = [n for n in MODULES if layer_of(n) == 1]
    assert envs, "no environment module found"
    for name in envs:
        for dep in GRAPH[name]:
            assert layer_of(dep) <= 1, f"{name} imports {dep}"


def test_no_import_cycle():
    # a package importing its own modules is not a cycle unless a module imports the package back
    graph = {n: {d for d in deps if not _is_package_of(n, d)} for n, deps in GRAPH.items()}
    state, stack, cycles = {}, [], []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for d in sorted(graph[n]):
            if state.get(d) == "open":
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[n] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_over_500_lines(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= 500, f"{name} has {lines} lines"


def test_the_walk_sees_imports_inside_functions():
    # goalmap.experiments.registry imports goalmap.envs only inside a method
    assert "goalmap.envs" in GRAPH["goalmap.experiments.registry"]
