"""The shape of the package, read from its source: the pure core imports no I/O, and the project's
import graph has no cycle.

The checker parses every module with ``ast`` and collects every import statement anywhere in it:
at the top, inside functions and classes, and under ``if TYPE_CHECKING:`` (those count too: an
import the type checker needs is still a dependency, and counting it keeps the rule simple).
Relative imports are resolved; ``from pkg import name`` points at the submodule ``pkg.name`` when
there is one, else at ``pkg``. Importing a module also runs the ``__init__`` of every package
above it, so the forbidden-import check follows those too; the cycle check follows only the
modules named by the statements (a package importing its own submodules is not a cycle).
Only project-internal imports are followed: third-party libraries (numpy, protobuf) are not
looked into, and dynamic imports (``importlib.import_module``) are not seen.
"""

from __future__ import annotations

import ast
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import susano_ai

PACKAGE = "susano_ai"
PACKAGE_DIR = Path(susano_ai.__file__).resolve().parent

# Top-level names of the modules the pure core must not load (``serial`` covers ``serial.tools``;
# pyserial-asyncio is the separate top-level ``serial_asyncio``).
FORBIDDEN = frozenset(
    {"asyncio", "socket", "selectors", "serial", "serial_asyncio", "threading", "subprocess"}
)

# The pure core. A name ending in ".*" is the whole package (its ``__init__`` and every module
# below it); OPTIONAL modules are checked when their file exists.
PURE_CORE = (
    "susano_ai.tick.*",
    "susano_ai.planner.*",
    "susano_ai.tracker",
    "susano_ai.world",
    "susano_ai.field",
    "susano_ai.vision.codec",
    "susano_ai.vision.frames",
    "susano_ai.vision.camera",
    "susano_ai.referee",
    "susano_ai.radio.payload",
    "susano_ai.radio.types",
    "susano_ai.radio.xbee",
    "susano_ai.sim.core",
    "susano_ai.sim.physics",
    "susano_ai.sim.setup",
    "susano_ai.sim.protocol",
)
OPTIONAL = ("susano_ai.radio.session",)

# Generated protobuf code: leaves for the forbidden check, left out of the cycle check.
GENERATED = "susano_ai.proto"


@dataclass(frozen=True, slots=True)
class Edge:
    """``source`` imports ``target`` at ``line``; ``parent`` when ``target`` is a package whose
    ``__init__`` runs because a module below it is imported."""

    source: str
    target: str
    line: int  # 0: not a statement (a module's own packages run before it)
    parent: bool = False

    def describe(self) -> str:
        where = f"{self.source}:{self.line}" if self.line else self.source
        how = " (package __init__)" if self.parent else ""
        return f"{where} -> {self.target}{how}"


@dataclass(frozen=True, slots=True)
class ImportGraph:
    """The project's modules (name -> whether it is a package), the imports between them, and
    the external modules each one imports (top-level name, with the line)."""

    modules: dict[str, bool]
    internal: dict[str, list[Edge]]
    external: dict[str, list[tuple[str, int]]]


def discover(root: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` (whose folder is ``root``) by dotted name."""
    found: dict[str, Path] = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join([package, *parts])] = path
    return found


def _resolve_base(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute module of ``from <level dots><name> import ...`` written in ``module``."""
    if level == 0:
        return name or ""
    parts = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        parts = parts[: len(parts) - (level - 1)]
    return ".".join([*parts, name] if name else parts)


def _parents(target: str, package: str) -> list[str]:
    """The packages above ``target`` inside the project (outermost first)."""
    parts = target.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))] if parts[0] == package else []


def imports_of(
    module: str, is_package: bool, tree: ast.Module, modules: dict[str, bool]
) -> list[tuple[str, int]]:
    """Every (imported module, line) of a parsed module, absolute, in source order."""
    out: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_base(module, is_package, node.level, node.module)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                out.append((sub if sub in modules else base, node.lineno))
    return sorted(out, key=lambda item: item[1])


def build_graph(root: Path, package: str) -> ImportGraph:
    files = discover(root, package)
    modules = {name: path.name == "__init__.py" for name, path in files.items()}
    internal: dict[str, list[Edge]] = {name: [] for name in modules}
    external: dict[str, list[tuple[str, int]]] = {name: [] for name in modules}
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for target, line in imports_of(name, modules[name], tree, modules):
            top = target.split(".")[0]
            if top != package:
                external[name].append((top, line))
                continue
            # A project name that is no module (a typo would fail at import time anyway):
            # count the nearest package that exists.
            while target not in modules and "." in target:
                target = target.rsplit(".", 1)[0]
            edges = [Edge(name, p, line, parent=True) for p in _parents(target, package)]
            edges.append(Edge(name, target, line))
            internal[name] += [e for e in edges if e.target != name]
    return ImportGraph(modules, internal, external)


def expand(patterns: tuple[str, ...], modules: dict[str, bool]) -> tuple[list[str], list[str]]:
    """The modules the patterns name, and the patterns that name nothing."""
    selected: list[str] = []
    missing: list[str] = []
    for pattern in patterns:
        if pattern.endswith(".*"):
            pkg = pattern[:-2]
            names = [m for m in modules if m == pkg or m.startswith(pkg + ".")]
        else:
            names = [pattern] if pattern in modules else []
        if not names:
            missing.append(pattern)
        selected += names
    return selected, missing


def forbidden_chains(graph: ImportGraph, start: str, forbidden: frozenset[str]) -> list[str]:
    """One shortest import chain from ``start`` to each forbidden module it loads, following
    project imports and package ``__init__``s (``start``'s own packages included)."""
    came_from: dict[str, Edge | None] = {start: None}
    queue = deque([start])
    for package in _parents(start, start.split(".")[0]):
        came_from[package] = Edge(start, package, 0, parent=True)
        queue.append(package)
    chains: dict[str, str] = {}
    while queue:
        module = queue.popleft()
        for top, line in graph.external[module]:
            if top in forbidden and top not in chains:
                steps: list[str] = []
                edge = came_from[module]
                while edge is not None:
                    steps.append(edge.describe())
                    edge = came_from[edge.source]
                chains[top] = " ; ".join([*reversed(steps), f"{module}:{line} -> {top}"])
        for edge in graph.internal[module]:
            if edge.target not in came_from:
                came_from[edge.target] = edge
                queue.append(edge.target)
    return [chains[top] for top in sorted(chains)]


def find_cycles(graph: ImportGraph, exclude: str) -> list[str]:
    """One cycle from each strongly connected group of modules (Tarjan), following the modules
    the import statements name; modules under ``exclude`` are left out."""

    def kept(name: str) -> bool:
        return name != exclude and not name.startswith(exclude + ".")

    nodes = sorted(n for n in graph.modules if kept(n))
    succ = {
        n: sorted({e.target for e in graph.internal[n] if not e.parent and kept(e.target)})
        for n in nodes
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def connect(v: str) -> None:  # recursion depth is bounded by the module count
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in succ[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for n in nodes:
        if n not in index:
            connect(n)
    return [_cycle_in(graph, sorted(group)) for group in sorted(groups)]


def _cycle_in(graph: ImportGraph, group: list[str]) -> str:
    """A shortest cycle through the first module of a strongly connected group, with lines."""
    members = set(group)
    start = group[0]
    came_from: dict[str, Edge] = {}
    queue = deque([start])
    while queue:
        module = queue.popleft()
        for edge in graph.internal[module]:
            if edge.parent or edge.target not in members:
                continue
            if edge.target == start:
                steps = [edge]
                while steps[-1].source != start:
                    steps.append(came_from[steps[-1].source])
                return " ; ".join(e.describe() for e in reversed(steps))
            if edge.target not in came_from:
                came_from[edge.target] = edge
                queue.append(edge.target)
    raise AssertionError(f"no cycle through {start} in {group}")  # Tarjan said there is one


def core_problems(
    graph: ImportGraph, core: tuple[str, ...], optional_core: tuple[str, ...]
) -> list[str]:
    """Every way the pure core breaks the rule, as readable lines (empty when it holds)."""
    required, missing = expand(core, graph.modules)
    optional, _ = expand(optional_core, graph.modules)
    problems = [f"{pattern}: listed as pure core but no such module" for pattern in missing]
    for module in required + optional:
        problems += [
            f"{module} loads a forbidden module: {chain}"
            for chain in forbidden_chains(graph, module, FORBIDDEN)
        ]
    return problems


# -- the project ---------------------------------------------------------------------------


def test_pure_core_imports_no_io() -> None:
    problems = core_problems(build_graph(PACKAGE_DIR, PACKAGE), PURE_CORE, OPTIONAL)
    assert not problems, "\n".join(problems)


def test_import_graph_has_no_cycle() -> None:
    cycles = find_cycles(build_graph(PACKAGE_DIR, PACKAGE), exclude=GENERATED)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_pure_core_list_names_real_modules() -> None:
    """Guard against the checks passing vacuously: the packages are found, imports are seen."""
    graph = build_graph(PACKAGE_DIR, PACKAGE)
    selected, missing = expand(PURE_CORE, graph.modules)
    assert not missing
    assert "susano_ai.tick.core" in selected and "susano_ai.planner.planner" in selected
    assert graph.external["susano_ai.sim.simulator"], "the edges' imports are seen"


# -- the checker itself, on a package written for the test ---------------------------------


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_checker_reports_forbidden_chains_and_cycles(tmp_path: Path) -> None:
    root = tmp_path / "pkg"
    _write(
        root,
        {
            "__init__.py": "",
            "core.py": "from . import helper\nfrom .sub import leaf\n",
            "helper.py": "def f() -> None:\n    from .edge import io\n",
            "edge/__init__.py": "",
            "edge/io.py": "import json\nimport socket\n",
            "sub/__init__.py": "from ..typed import T\n",
            "sub/leaf.py": "x = 1\n",
            "typed.py": (
                "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import threading\n"
            ),
            "a.py": "import pkg.b\n",
            "b.py": "from .c import thing\n",
            "c.py": "from pkg import a\nthing = 1\n",
            "p/__init__.py": "from . import q\n",  # a package importing its own module: no cycle
            "p/q.py": "from . import r\n",
            "p/r.py": "",
            "gen/__init__.py": "",
            "gen/x.py": "from . import y\n",
            "gen/y.py": "from .x import *\n",
        },
    )
    graph = build_graph(root, "pkg")

    assert forbidden_chains(graph, "pkg.core", FORBIDDEN) == [
        "pkg.core:1 -> pkg.helper ; pkg.helper:2 -> pkg.edge.io ; pkg.edge.io:2 -> socket",
        "pkg.core:2 -> pkg.sub (package __init__) ; pkg.sub:1 -> pkg.typed ; "
        "pkg.typed:3 -> threading",
    ]
    # Importing a module runs its packages' __init__ first.
    assert forbidden_chains(graph, "pkg.sub.leaf", FORBIDDEN) == [
        "pkg.sub.leaf -> pkg.sub (package __init__) ; pkg.sub:1 -> pkg.typed ; "
        "pkg.typed:3 -> threading"
    ]
    assert forbidden_chains(graph, "pkg.c", FORBIDDEN) == []

    problems = core_problems(graph, ("pkg.p.*", "pkg.helper", "pkg.gone"), ("pkg.maybe",))
    assert problems == [
        "pkg.gone: listed as pure core but no such module",
        "pkg.helper loads a forbidden module: "
        "pkg.helper:2 -> pkg.edge.io ; pkg.edge.io:2 -> socket",
    ]

    # The cycle in the excluded (generated) package is not reported; the package importing its
    # own modules is no cycle.
    assert find_cycles(graph, exclude="pkg.gen") == [
        "pkg.a:1 -> pkg.b ; pkg.b:1 -> pkg.c ; pkg.c:1 -> pkg.a"
    ]
    assert len(find_cycles(graph, exclude="pkg.none")) == 2
