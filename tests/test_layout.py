"""The package's layout rules, read from the source: imports, layers, no registration on import.

The import graph is built from the AST of every file of ``stewart_twin``: ``import`` and
``from ... import`` statements at module level, inside functions (lazy imports) and under
``if TYPE_CHECKING:``. An edge goes to the module named (``from a.b import c`` to ``a.b.c`` when
that is a module, else to ``a.b``), not to its parent packages: a parent's ``__init__`` runs
first, but it only re-exports, and a real cycle through it shows up as an edge to the package.

* Cycles: every import that runs (module level and lazy) counts; ``TYPE_CHECKING`` imports never
  run and are left out.
* Layers: every import counts, lazy and ``TYPE_CHECKING`` ones included.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

from tests.paths import REPO_ROOT

PKG = REPO_ROOT / "stewart_twin"

CORE_LAYERS = (
    "core",
    "cues",
    "perception",
    "washout",
    "platform",
    "loop",
    "analysis",
    "batch",
    "live",
)
"""Subpackages / modules of ``stewart_twin`` that must never import viz or cli."""

ENTRY_POINTS = ("stewart_twin.__main__", "stewart_twin.cli.__main__")
"""Modules that run the command line when imported (not imported by the import test)."""


@dataclass(frozen=True)
class Import:
    target: str  # a stewart_twin module, or the top-level name of another package
    lazy: bool  # inside a function body
    typing_only: bool  # under ``if TYPE_CHECKING:``
    line: int


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO_ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


@cache
def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    return {_module_name(f): f for f in sorted(PKG.rglob("*.py"))}


def _resolve(name: str) -> str:
    """The longest prefix of ``name`` that is a stewart_twin module."""
    mods = modules()
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name


def _is_type_checking(test: ast.expr) -> bool:
    return "TYPE_CHECKING" in ast.unparse(test)


@cache
def imports_of(module: str) -> tuple[Import, ...]:
    """All imports of ``module`` (targets inside stewart_twin resolved to modules)."""
    path = modules()[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    out: list[Import] = []

    def add(name: str, node: ast.stmt, lazy: bool, typing_only: bool) -> None:
        if name == "stewart_twin" or name.startswith("stewart_twin."):
            target = _resolve(name)
        else:
            target = name.partition(".")[0]
        out.append(Import(target, lazy, typing_only, node.lineno))

    def visit(node: ast.AST, lazy: bool, typing_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.body:
                    visit_node(stmt, lazy, True)
                for stmt in child.orelse:
                    visit_node(stmt, lazy, typing_only)
            else:
                visit_node(child, lazy, typing_only)

    def visit_node(node: ast.AST, lazy: bool, typing_only: bool) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node, lazy, typing_only)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                add(sub if sub in modules() else source, node, lazy, typing_only)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            visit(node, True, typing_only)
        else:
            visit(node, lazy, typing_only)

    visit(tree, False, False)
    return tuple(out)


def _internal_graph(*, runtime_only: bool) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for m in modules():
        graph[m] = {
            imp.target
            for imp in imports_of(m)
            if imp.target in modules()
            and imp.target != m
            and not (runtime_only and imp.typing_only)
        }
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1 or v in graph[v]:
                        out.append(sorted(comp))
    return out


def _in_layer(module: str, layers: tuple[str, ...]) -> bool:
    rest = module.removeprefix("stewart_twin.")
    return module != "stewart_twin" and rest.split(".")[0] in layers


# ------------------------------------------------------------------------------ the graph itself


def test_the_cycle_finder_finds_cycles() -> None:
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_module_level_lazy_and_typing_imports() -> None:
    loop = {i.target: i for i in imports_of("stewart_twin.loop")}
    assert not loop["stewart_twin.registry"].lazy
    assert loop["stewart_twin.platform.twin"].lazy
    registry = imports_of("stewart_twin.registry")
    assert any(i.target == "stewart_twin.washout.base" and i.typing_only for i in registry)
    assert any(i.target == "stewart_twin.washout.classical" and i.lazy for i in registry)
    assert len(modules()) > 60


# ------------------------------------------------------------------------------ the rules


def test_no_import_cycles() -> None:
    assert find_cycles(_internal_graph(runtime_only=True)) == []


def test_core_layers_never_import_viz_or_cli() -> None:
    bad = [
        f"{m}:{imp.line} imports {imp.target}"
        for m in modules()
        if _in_layer(m, CORE_LAYERS)
        for imp in imports_of(m)
        if _in_layer(imp.target, ("viz", "cli"))
    ]
    assert bad == []


def test_no_hand_rolled_process_pools() -> None:
    """Independent runs go through the batch engine (stewart_twin.batch.engine), nowhere else."""
    pools = ("multiprocessing", "concurrent")  # concurrent.futures' process and thread pools
    bad = []
    for f in sorted([*PKG.rglob("*.py"), *(REPO_ROOT / "tools").rglob("*.py")]):
        text = f.read_text(encoding="utf-8")
        for node in ast.walk(ast.parse(text)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            bad += [f"{f.name}:{node.lineno} imports {n}" for n in names if n.startswith(pools)]
        if "ProcessPoolExecutor" in text or "get_context(" in text:
            bad.append(f"{f.name} names a process pool")
    assert bad == []


def _runtime_closure(module: str) -> set[str]:
    """Everything (internal modules and external top-level names) ``module`` imports when
    imported: module-level imports only, transitively."""
    seen: set[str] = set()
    todo = [module]
    while todo:
        m = todo.pop()
        for imp in imports_of(m):
            if imp.lazy or imp.typing_only or imp.target in seen:
                continue
            seen.add(imp.target)
            if imp.target in modules():
                todo.append(imp.target)
    return seen


def test_a_washout_knows_no_mujoco_and_no_twin() -> None:
    forbidden = {"mujoco", "stewart_twin.platform.twin"}
    washouts = [m for m in modules() if _in_layer(m, ("washout",))]
    assert washouts
    direct = [
        f"{m}:{imp.line} imports {imp.target}"
        for m in washouts
        for imp in imports_of(m)
        if imp.target in forbidden
    ]
    assert direct == []
    indirect = {m: sorted(_runtime_closure(m) & forbidden) for m in washouts}
    assert {m: v for m, v in indirect.items() if v} == {}


def _import_time_calls(node: ast.AST) -> list[ast.Call]:
    """Calls that run when the module is imported (function bodies excluded)."""
    out = []
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            continue
        if isinstance(child, ast.Call):
            out.append(child)
        out += _import_time_calls(child)
    return out


def test_nothing_registers_a_washout_when_imported() -> None:
    calls = [
        f"{m}:{call.lineno}"
        for m, path in modules().items()
        for call in _import_time_calls(ast.parse(path.read_text(encoding="utf-8")))
        if "register" in ast.unparse(call.func)
    ]
    assert calls == []


# ------------------------------------------------------------------------------ importing it all

_IMPORT_ALL = """
import importlib, json, sys
import stewart_twin.registry as r
def table():
    return {"washouts": {k: f"{v.__module__}.{v.__qualname__}" for k, v in r.WASHOUTS.items()},
            "compare": list(r.COMPARE_WASHOUTS), "params": dict(r.PARAMS_TYPES)}
before = table()
failed = {}
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except Exception as exc:
        failed[name] = f"{type(exc).__name__}: {exc}"
print(json.dumps({"before": before, "after": table(), "failed": failed}))
"""


@pytest.fixture(scope="module")
def imported_all() -> dict:
    names = [m for m in modules() if m not in ENTRY_POINTS]
    proc = subprocess.run(
        [sys.executable, "-c", _IMPORT_ALL, *names],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=600,
        check=True,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_every_module_imports(imported_all: dict) -> None:
    assert imported_all["failed"] == {}


def test_importing_the_package_registers_nothing(imported_all: dict) -> None:
    before, after = imported_all["before"], imported_all["after"]
    assert after == before
    assert set(before["washouts"]) >= {"classical", "classical-tuned", "mpc"}
    assert all(v.startswith("stewart_twin.registry.") for v in before["washouts"].values())


def test_every_package_ships_in_the_wheel() -> None:
    import tomllib

    cfg = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {
        ".".join(p.parent.relative_to(REPO_ROOT).parts)
        for p in PKG.rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    for pkg, folder in cfg["package-dir"].items():
        assert (REPO_ROOT / folder / "__init__.py").exists(), pkg
        assert pkg in listed
