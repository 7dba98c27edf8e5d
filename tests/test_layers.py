"""The import rules of ARCHITECTURE.md, checked on the source itself.

Every import between qlearn's modules is read from the syntax tree of every file
under src/qlearn: imports point down the layers only, there is no cycle, imports
sit at the top of files except the optional extras' (each lazy, in its one
place), and `import qlearn` loads none of the extras.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

# Top to bottom. A module may import modules of its own unit (its first listed
# prefix) or of units below it, never above. kernels/ is last: it imports nothing
# of qlearn outside itself.
LAYERS = [
    ["qlearn.__main__"],
    ["qlearn.cli"],  # surfaces (later: qlearn.sweep)
    ["qlearn.web"],
    ["qlearn.sweep"],
    ["qlearn.bench"],
    ["qlearn.book"],
    ["qlearn.apps"],
    ["qlearn.application"],  # the apps' registry: each app declares itself there
    ["qlearn.console"],
    ["qlearn.plots"],
    ["qlearn.agents"],
    ["qlearn.evaluate"],
    ["qlearn.protocol"],
    ["qlearn.planning"],
    ["qlearn.longrun"],
    ["qlearn.envs"],
    ["qlearn.tiles"],
    ["qlearn.mdp"],
    ["qlearn.schedules"],
    ["qlearn.progress"],
    ["qlearn.io"],
    ["qlearn.seeding"],
    ["qlearn.scores"],
    ["qlearn.errors"],
    ["qlearn._version"],
    ["qlearn.kernels"],
]

# The optional extras: where each may be imported, and the only imports allowed
# inside a function (file -> modules), all of them the extras' gates.
EXTRAS = {
    "torch": "qlearn.agents.dqn",
    "tensorboard": "qlearn.agents.dqn.logger",
    "matplotlib": "qlearn.plots",
    "pettingzoo": "qlearn.apps.tictactoe.pettingzoo_env",
    "quantecon": "qlearn.bench.planning",
    "fastapi": "qlearn.web",
    "uvicorn": "qlearn.cli.serve",
    "ray": "qlearn.sweep.ray_backend",
    "optuna": "qlearn.sweep.search",
    "onnx": "qlearn.agents.dqn.export",
}
LAZY = {
    "qlearn.agents.dqn": {"qlearn.agents.dqn.agent"},  # loads torch on first use of DQN
    "qlearn.agents.dqn.logger": {"torch.utils.tensorboard"},
    "qlearn.agents.dqn.export": {"onnx"},  # the export extra, on DQN.export_onnx
    # numba's inliner, 0.4 s of a start-up, needed only when a kernel compiles
    "qlearn.kernels.jit": {"numba.core.inline_closurecall"},
    "qlearn.plots": {"matplotlib", "matplotlib.pyplot"},
    "qlearn.apps.tictactoe.pettingzoo_env": {"pettingzoo", "pettingzoo.classic"},
    "qlearn.bench.planning": {"quantecon.markov"},
    "qlearn.cli.serve": {  # the web extra, on `qlearn serve`
        "uvicorn",
        "uvicorn.protocols.http.h11_impl",
        "qlearn.web.app",
    },
    "qlearn.sweep.run": {
        "qlearn.sweep.ray_backend",
        "qlearn.sweep.search",
        "pyarrow",
        "pyarrow.parquet",
    },
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted((SRC / "qlearn").rglob("*.py"))}


def _imports(name: str) -> list[tuple[str, bool, int]]:
    """(imported module, inside a function or class?, line) for every import of a module."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, bool, int]] = []

    def visit(node: ast.AST, nested: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)
            )
            if isinstance(child, ast.Import):
                found.extend((a.name, inner, child.lineno) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - child.level + 1])
                    base = f"{base}.{child.module}" if child.module else base
                for a in child.names:  # `from pkg import submodule` imports the submodule
                    sub = f"{base}.{a.name}"
                    found.append((sub if sub in MODULES else base, inner, child.lineno))
            visit(child, inner)

    visit(tree, False)
    return found


def _unit(name: str) -> int:
    for rank, prefixes in enumerate(LAYERS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            return rank
    raise AssertionError(f"{name} is in no layer of LAYERS: add it where it belongs")


GRAPH = {m: {i for i, _, _ in _imports(m) if i in MODULES} for m in MODULES}


def test_every_module_has_a_layer():
    for m in MODULES:
        if m != "qlearn":
            _unit(m)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "qlearn"))
def test_imports_point_down_the_layers(module):
    rank = _unit(module)
    for imported, _, line in _imports(module):
        if imported not in MODULES:
            continue
        assert imported != "qlearn", f"{module}:{line} imports the package root"
        assert _unit(imported) >= rank, (
            f"{module}:{line} imports {imported}, a layer above it (see ARCHITECTURE.md)"
        )


def test_apps_do_not_import_each_other():
    for m in MODULES:
        if m.startswith("qlearn.apps.") and m.count(".") >= 2:
            app = m.split(".")[2]
            for imported in GRAPH[m]:
                if imported.startswith("qlearn.apps."):
                    assert imported.split(".")[2] == app, f"{m} imports another app: {imported}"


def test_no_import_cycle():
    """Tarjan's strongly connected components: every one must be a single module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in GRAPH[v]:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            connect(v)
    assert cycles == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_sit_at_the_top_except_the_extras_gates(module):
    for imported, nested, line in _imports(module):
        if nested:
            assert imported in LAZY.get(module, set()), (
                f"{module}:{line} imports {imported} inside a function: move it to the top "
                "(only the optional extras' gates import lazily)"
            )


@pytest.mark.parametrize("extra,home", sorted(EXTRAS.items()))
def test_each_extra_is_imported_in_its_one_place(extra, home):
    for m in MODULES:
        for imported, _, line in _imports(m):
            if imported == extra or imported.startswith(extra + "."):
                assert m == home or m.startswith(home + "."), f"{m}:{line} imports {extra}"


# Private names of other kinds' objects that are theirs to use: namedtuple's methods,
# torch's fused optimizer step, and numba's cache hooks (the locator base class and
# the list of locators a cache tries, which numba's own caches extend).
FOREIGN_PRIVATE = {
    "_replace", "_asdict", "_fields", "_make", "_foreach_lerp_", "_CacheLocator",
    "_locator_classes",
}  # fmt: skip


def _private_uses(source: str) -> list[tuple[int, str]]:
    """(line, name) for each private name a module takes from elsewhere: ``from m
    import _x``, and ``obj._x`` on an object other than self or cls whose ``_x`` the
    module does not define itself."""
    tree = ast.parse(source)
    own = {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.ClassDef))} | {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)
    }
    found = []
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and n.module != "__future__":
            names = [a.name for a in n.names if a.name.startswith("_")]
            found += [(n.lineno, a) for a in names if not (a.startswith("__") and a.endswith("__"))]
        elif isinstance(n, ast.Attribute) and n.attr.startswith("_"):
            dunder = n.attr.startswith("__") and n.attr.endswith("__")
            base = n.value.id if isinstance(n.value, ast.Name) else None
            if dunder or base in ("self", "cls") or n.attr in own | FOREIGN_PRIVATE:
                continue
            found.append((n.lineno, n.attr))
    return found


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_is_used_outside_its_module(module):
    uses = _private_uses(MODULES[module].read_text())
    assert not uses, f"{module} uses private names of other modules: {uses}"


LONGEST = 60  # lines a function may take outside kernels/ (ARCHITECTURE.md: one job, one screen)


def _code_lines(n: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """A function's lines, its docstring not counted (numpydoc sections are long)."""
    lines = (n.end_lineno or n.lineno) - n.lineno + 1
    first = n.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
        if isinstance(first.value.value, str):
            lines -= (first.end_lineno or first.lineno) - first.lineno + 1
    return lines


def _long_functions(source: str) -> list[tuple[str, int]]:
    tree = ast.parse(source)
    return [
        (n.name, _code_lines(n))
        for n in ast.walk(tree)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and _code_lines(n) > LONGEST
    ]


@pytest.mark.parametrize("module", sorted(m for m in MODULES if not m.startswith("qlearn.kernels")))
def test_functions_fit_on_a_screen(module):
    """Kernel loops may be longer (each says why); no other function is."""
    assert not _long_functions(MODULES[module].read_text()), module


def test_import_qlearn_and_its_command_line_load_no_extra():
    code = (
        "import sys, qlearn, qlearn.cli; "
        "print(sorted(m for m in ('torch', 'matplotlib', 'pettingzoo', 'tensorboard', "
        "'fastapi', 'uvicorn', 'ray') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_checks_can_fail():
    """A control: the readers of this file see a planted upward import and a cycle."""
    assert _unit("qlearn.kernels.td") > _unit("qlearn.mdp")  # kernels -> mdp would go up
    assert "qlearn.mdp" in GRAPH["qlearn.evaluate"]  # edges are found at all
    assert _long_functions("def f():\n" + "    x = 1\n" * 60) == [("f", 61)]
    assert _long_functions('def f():\n    """Doc."""\n' + "    x = 1\n" * 59) == []
    planted = "from qlearn.envs.registry import _family\nagent._prepare(1)\nself._ok = 1\n"
    assert _private_uses(planted) == [(1, "_family"), (2, "_prepare")]
    assert ("qlearn.agents.dqn.agent", True) in {
        (i, n) for i, n, _ in _imports("qlearn.agents.dqn")
    }
