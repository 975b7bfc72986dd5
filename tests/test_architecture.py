"""The package's structure, read from the source with ``ast``: no import cycles, nothing
outside the CLI imports it, the layers of every package run one way (:data:`LAYERS`, the
table of docs/design/layout.md: model -> set-ups -> simulation -> estimation -> experiment ->
plant -> live / sweep / studies / view -> plots -> CLI), and the compiled kernels
are reached only through the model layer (the system contract). Module-level *and*
function-level imports are edges; imports under ``if TYPE_CHECKING:`` are not. The checker
is itself tested on a small fake package."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "tendoscope"


# --------------------------------------------------------------------------- the checker


def _modules(root: Path, package: str) -> dict[str, Path]:
    out = {}
    for p in sorted((root / package).rglob("*.py")):
        parts = list(p.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, module: str, is_pkg: bool, known: set[str]) -> set[str]:
    """Modules of ``known`` that ``module`` imports anywhere (TYPE_CHECKING blocks excluded)."""
    found: set[str] = set()

    def resolve(name: str):
        # the longest known prefix: 'a.b.c' (a module) or 'a.b' (a package's attribute)
        parts = name.split(".")
        for k in range(len(parts), 0, -1):
            cand = ".".join(parts[:k])
            if cand in known:
                return cand
        return None

    def visit(node):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for a in node.names:
                r = resolve(a.name)
                if r:
                    found.add(r)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                r = resolve(f"{mod}.{a.name}") or resolve(mod)
                if r:
                    found.add(r)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    found.discard(module)
    return found


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    mods = _modules(root, package)
    known = set(mods)
    return {m: _imports(ast.parse(p.read_text(), str(p)), m, p.name == "__init__.py", known)
            for m, p in mods.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def _in(module: str, *packages: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in packages)


BASE = "base"
"""The top-level modules (``errors``, ``status``, ``fileio``, ``progress``, ``limits``, ...)."""

_BELOW = ["model", "setups", "simulation", "estimation", "experiment", "plant"]

LAYERS: dict[str, frozenset] = {
    # package -> the packages it may import (besides itself); docs/design/layout.md's table
    BASE: frozenset(),
    "model": frozenset({BASE}),
    "setups": frozenset({BASE, "model"}),
    "simulation": frozenset({BASE, "model", "setups"}),
    "estimation": frozenset({BASE, "model", "setups", "simulation"}),
    "experiment": frozenset({BASE, *_BELOW[:4]}),
    "plant": frozenset({BASE, *_BELOW[:5]}),
    "live": frozenset({BASE, *_BELOW}),
    "sweep": frozenset({BASE, *_BELOW}),
    "studies": frozenset({BASE, *_BELOW}),
    "view": frozenset({BASE, "model", "setups"}),
    "plots": frozenset({BASE, *_BELOW, "sweep", "studies"}),
    "cli": frozenset({BASE, *_BELOW, "live", "sweep", "studies", "view", "plots"}),
}
"""The layer order of every package: robot description / model -> set-ups -> simulation ->
estimation -> experiment -> plant -> live, sweep, studies (view: the model only) -> plots ->
CLI. A package not listed here is a test failure (give it a row here and in the layout doc)."""


def package_of(module: str, package: str = PACKAGE) -> str:
    """``model`` for ``tendoscope.model.gvs``; :data:`BASE` for a top-level module."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else BASE


def layer_violations(graph: dict[str, set[str]], package: str = PACKAGE, packages=None) -> list[str]:
    """Every import against :data:`LAYERS` (``packages``: the subpackages that exist, so a
    new one without a row is reported too), plus the special rules: only the CLI and
    ``__main__`` import the CLI; the compiled kernels only through the model layer."""
    P = package
    bad = []
    for name in sorted(packages or ()):
        if name not in LAYERS:
            bad.append(f"{P}.{name}: a package without a row in LAYERS (tests/test_architecture.py)")
    for m, deps in sorted(graph.items()):
        a = package_of(m, P)
        for d in sorted(deps):
            b = package_of(d, P)
            if m == f"{P}.__main__" and b == "cli":
                continue
            if b == "cli" and a != "cli":
                bad.append(f"{m} -> {d} (only the CLI and __main__ may import the CLI)")
            elif a != b and a in LAYERS and b not in LAYERS.get(a, ()):
                bad.append(f"{m} -> {d} ({a} may import {', '.join(sorted(LAYERS[a])) or 'nothing'})")
            if d == f"{P}.model._kernels" and a != "model":
                bad.append(f"{m} -> {d} (kernels only through the model's system contract)")
    return bad


# --------------------------------------------------------------------------- the package


GRAPH = import_graph(SRC, PACKAGE)


def test_the_graph_is_read():
    assert len(GRAPH) > 30
    assert "tendoscope.model.gvs" in GRAPH["tendoscope.simulation.statics"]
    # function-level imports count: the disk tendon kind builds disk routings lazily
    assert "tendoscope.model.disks" in GRAPH["tendoscope.model.tendon_kinds"]


def test_no_import_cycles():
    assert cycles(GRAPH) == []


PACKAGES = sorted(p.name for p in (SRC / PACKAGE).iterdir() if (p / "__init__.py").is_file())


def test_every_package_has_a_layer():
    assert set(PACKAGES) - set(LAYERS) == set()
    assert set(LAYERS) - {BASE} == set(PACKAGES) - {"data"}


def test_layers_run_one_way():
    assert layer_violations(GRAPH, packages=set(PACKAGES) - {"data"}) == []


# --------------------------------------------------------------------------- the checker can fail


def _fake(tmp_path: Path, files: dict[str, str]) -> dict[str, set[str]]:
    for name, text in files.items():
        p = tmp_path / "fake" / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return import_graph(tmp_path, "fake")


def test_checker_finds_a_function_level_cycle(tmp_path):
    g = _fake(tmp_path, {
        "__init__.py": "",
        "a.py": "from fake import b\n",
        "b.py": "def f():\n    from fake.c import thing\n    return thing\n",
        "c.py": "import fake.a\nthing = 1\n",
        "d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from fake import a\n",
    })
    assert g["fake.b"] == {"fake.c"} and g["fake.d"] == set()
    assert cycles(g) == [["fake.a", "fake.b", "fake.c"]]


def test_checker_ignores_type_checking_and_sees_relative_imports(tmp_path):
    g = _fake(tmp_path, {
        "__init__.py": "",
        "a.py": "from . import b\n",
        "b.py": "import typing\nif typing.TYPE_CHECKING:\n    from .a import x\n",
        "sub/__init__.py": "from ..a import b\n",
    })
    assert g["fake.a"] == {"fake.b"} and g["fake.b"] == set()
    assert g["fake.sub"] == {"fake.a"}  # b is an attribute of module a here
    assert cycles(g) == []


@pytest.mark.parametrize("importer, target", [
    ("model.gvs", "simulation.statics"),
    ("model.robotfile", "setups"),                 # the arrow issue 16 removed
    ("experiment.synthetic", "plant.recordings"),  # the other one
    ("estimation.sdre", "experiment.recording"),
    ("simulation.simulate", "plots.figures"),
    ("errors", "cli.common"),
    ("experiment.identify", "model._kernels"),
    ("setups.paper", "simulation.statics"),
    ("plant.rod", "live.engine"),
    ("sweep.task", "plots.sweep"),
    ("live.engine", "view.scene"),
    ("view.geometry", "experiment.recording"),
    ("studies.bench", "cli.bench"),
    ("plots.sweep", "live.rows"),
])
def test_checker_finds_layer_violations(importer, target):
    g = {f"{PACKAGE}.{importer}": {f"{PACKAGE}.{target}"}}
    assert layer_violations(g)


@pytest.mark.parametrize("importer, target", [
    ("estimation.setup", "simulation.basis_fit"), ("plant.recordings", "experiment.recording"),
    ("cli.view", "view.scene"), ("__main__", "cli"), ("sweep.plants", "plant.recordings"),
    ("plots.sweep", "setups.paper"), ("model.gvs", "errors"),
])
def test_checker_allows_downward_imports(importer, target):
    g = {f"{PACKAGE}.{importer}": {f"{PACKAGE}.{target}"}}
    assert layer_violations(g) == []


def test_checker_finds_a_package_without_a_layer():
    assert layer_violations({}, packages={"model", "gadgets"}) == [
        "tendoscope.gadgets: a package without a row in LAYERS (tests/test_architecture.py)"]


PRIVATE_MODEL_ATTRS = {"_args", "_buf", "_cont", "_disk", "_disk_models", "_R", "_r", "_J", "_Jd",
                       "_accel", "_kin", "_grid", "_ones_e"}
PRIVATE_MODEL_ATTRS |= {"_kernel_args", "_kernel_work"}   # the kernels' named records (model.discretisation)


def private_reaches(root: Path, package: str = PACKAGE) -> list[str]:
    """``x._args`` etc. (the model's private buffers) used outside the model layer."""
    out = []
    for m, p in _modules(root, package).items():
        if _in(m, f"{package}.model"):
            continue
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            if isinstance(node, ast.Attribute) and node.attr in PRIVATE_MODEL_ATTRS:
                out.append(f"{m}:{node.lineno} .{node.attr}")
    return out


def test_only_the_model_layer_touches_the_models_private_buffers(tmp_path):
    assert private_reaches(SRC) == []
    _fake(tmp_path, {"__init__.py": "", "sim.py": "def f(model):\n    return model._args()\n"})
    assert private_reaches(tmp_path, "fake") == ["fake.sim:2 ._args"]
