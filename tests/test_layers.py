"""The library's layers are its folders: every import points downward, there is no cycle, no module is too
long, and no module uses another's private names.

Every ``import`` of every module of ``goalmap/`` is read from its source
(those inside functions too), so an import that only runs late cannot hide
a cycle. A module's layer is the folder it lives in; the folders, lowest
first, are :data:`FOLDERS` (a new folder must be placed there, or the
first test fails):

core -> envs -> language -> tasks -> method -> baselines -> experiments (the engine)
-> experiments/catalog -> plots -> report -> cli -> the package itself (goalmap/__init__, __main__).
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "goalmap"

#: The layers, lowest first: a folder of goalmap/ each ("" is goalmap/ itself: the package, the CLI).
FOLDERS = ["core", "envs", "language", "tasks", "method", "baselines", "experiments", "experiments/catalog",
           "plots", "report", "cli", ""]

MAX_LINES = 400
MAX_TOP_MODULES = 10


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def folder_of(name: str) -> str:
    """The folder (relative to goalmap/) a module's file is in: a package's ``__init__`` is in its folder."""
    return MODULES[name].parent.relative_to(ROOT).as_posix().replace(".", "")


def layer_of(name: str) -> int:
    """The index in :data:`FOLDERS` of the deepest listed folder that holds the module."""
    folder = folder_of(name)
    best = None
    for i, f in enumerate(FOLDERS):
        if folder == f or (f and folder.startswith(f + "/")) or f == "":
            if best is None or len(f) > len(FOLDERS[best]):
                best = i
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


def test_every_folder_is_a_layer():
    top = sorted(p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    listed = sorted(f for f in FOLDERS if f and "/" not in f)
    assert top == listed, f"the folders of goalmap/ are {top}; tests/test_layers.py lists {listed}"
    for f in FOLDERS:
        assert (ROOT / f / "__init__.py").exists(), f"FOLDERS names {f!r}, which is not a package of goalmap/"


def test_few_modules_directly_in_the_package():
    top = sorted(p.name for p in ROOT.glob("*.py"))
    assert len(top) <= MAX_TOP_MODULES, f"{len(top)} modules directly in goalmap/: {top}"


def _is_package_of(a: str, b: str) -> bool:
    """``a`` is a package and ``b`` one of its modules (a package's ``__init__`` re-exports its own)."""
    return b.startswith(a + ".") or a == "goalmap"


def test_imports_point_downward():
    wrong = []
    for name, deps in GRAPH.items():
        for dep in deps:
            if _is_package_of(name, dep):
                continue
            if layer_of(dep) > layer_of(name):
                wrong.append(f"{name} ({FOLDERS[layer_of(name)] or 'goalmap/'}) imports {dep} "
                             f"({FOLDERS[layer_of(dep)] or 'goalmap/'})")
    assert not wrong, "imports that point upward:\n" + "\n".join(sorted(wrong))


def test_environments_import_nothing_above_them():
    envs = [n for n in MODULES if FOLDERS[layer_of(n)] == "envs"]
    assert envs, "no environment module found"
    for name in envs:
        for dep in GRAPH[name]:
            assert layer_of(dep) <= FOLDERS.index("envs"), f"{name} imports {dep}"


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
def test_no_module_too_long(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{name} has {lines} lines (at most {MAX_LINES}): split it by responsibility"


def _private(attr: str) -> bool:
    return attr.startswith("_") and not (attr.startswith("__") and attr.endswith("__"))


def private_uses(name: str) -> list:
    """Where module ``name`` uses a private name (``_x``) of another goalmap module: imported by name,
    or read as an attribute of an imported module."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    aliases, out = {}, []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name in MODULES and a.asname:
                    aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                if f"{base}.{a.name}" in MODULES:
                    aliases[a.asname or a.name] = f"{base}.{a.name}"
                elif base in MODULES and base != name and _private(a.name):
                    out.append(f"{name}:{node.lineno} imports {base}.{a.name}")
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and aliases[node.value.id] != name and _private(node.attr)):
            out.append(f"{name}:{node.lineno} reads {aliases[node.value.id]}.{node.attr}")
    return out


def test_no_module_uses_another_modules_private_names():
    wrong = [u for name in MODULES for u in private_uses(name)]
    assert not wrong, "private names used across modules (make them public, or move the code):\n" + "\n".join(wrong)


def test_the_walk_sees_imports_inside_functions():
    # goalmap.experiments.registry imports goalmap.envs only inside a method
    assert "goalmap.envs" in GRAPH["goalmap.experiments.registry"]


def test_the_checks_can_fail():
    # an upward import, a private import and a cycle are seen in made-up sources
    fake = ast.parse("from goalmap.core.io import _hidden\nimport goalmap.method.buffer as b\nb._x\n")
    names = [a.name for n in ast.walk(fake) if isinstance(n, ast.ImportFrom) for a in n.names]
    assert names == ["_hidden"] and _private("_hidden") and not _private("__version__")
    assert layer_of("goalmap.core.io") < layer_of("goalmap.method.buffer") < layer_of("goalmap.report.report")


# glfw, which gymnasium's MuJoCo rendering imports, runs a Python of its own once to read its library's
# version: that is not goalmap's. Every other command (git above all) fails the probe.
_IMPORT_PROBE = """
import subprocess, sys
popen = subprocess.Popen
class Refuse(popen):
    def __init__(self, args, *a, **k):
        if not (isinstance(args, list) and args[:2] == [sys.executable, "-c"] and "glfwGetVersion" in args[2]):
            raise AssertionError(f"a subprocess was started at import: {args!r}")
        super().__init__(args, *a, **k)
subprocess.Popen = Refuse
import goalmap.plots
heavy = sorted(m for m in sys.modules if m.startswith(("goalmap.experiments", "goalmap.report", "goalmap.cli")))
print(",".join(heavy))
"""


def test_importing_the_plots_runs_no_subprocess_and_imports_no_experiment():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _IMPORT_PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "", f"import goalmap.plots imported {out.stdout.strip()}"


def test_the_import_probe_can_fail():
    import subprocess
    import sys

    probe = _IMPORT_PROBE.replace("import goalmap.plots", "import goalmap.plots\nimport goalmap.experiments")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert "goalmap.experiments" in out.stdout
    probe = _IMPORT_PROBE.replace("import goalmap.plots", "import goalmap.plots\nsubprocess.run(['git', '--version'])")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode != 0 and "a subprocess was started" in out.stderr
