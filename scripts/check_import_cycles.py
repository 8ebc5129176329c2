#!/usr/bin/env python3
"""Import cycles of a Python package, read from the source with ``ast`` (nothing is imported).

Every ``import`` counts, at module level or inside a function or class, except those under
``if TYPE_CHECKING:`` (they never run; the ``else`` branch does count). ``import a.b`` is an
edge to ``a.b``; ``from a import b`` is an edge to the module ``a.b`` when there is one, else
to ``a`` (a name defined in ``a``'s ``__init__``). Imports of modules outside the scanned
directories are ignored, and so is the implicit import of a module's parent packages (they are
initialised before the module itself). Dynamic imports (``importlib.import_module``) are not
seen.

    python scripts/check_import_cycles.py                      # tire_enveloping/ next to scripts/
    python scripts/check_import_cycles.py tire_enveloping/model

Prints one line per group of modules that import each other (a shortest cycle through the
group, with the file and line of each import, and the group's other modules) and exits 1 when there is any, 0 when there is none, 2 on
bad input.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Edge:
    """``src`` imports ``dst`` at ``path``:``line``."""

    src: str
    dst: str
    path: Path
    line: int


def module_name(path: Path) -> str:
    """Dotted name of a source file: its parent directories up to the last one with an
    ``__init__.py`` (``pkg/sub/__init__.py`` -> ``pkg.sub``)."""
    path = path.resolve()
    parts = [] if path.name == "__init__.py" else [path.stem]
    d = path.parent
    while (d / "__init__.py").is_file():
        parts.append(d.name)
        d = d.parent
    return ".".join(reversed(parts))


def modules_under(roots: Sequence[Path]) -> dict[str, Path]:
    """Dotted name -> file of every ``.py`` file under the roots."""
    out: dict[str, Path] = {}
    for root in roots:
        files = [root] if root.is_file() else sorted(root.rglob("*.py"))
        for f in files:
            out[module_name(f)] = f
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import statement that can run (skips the bodies of ``if TYPE_CHECKING:``)."""
    todo: list[ast.AST] = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """Absolute name of ``from <level dots><target> import ...`` inside ``module``."""
    if level == 0:
        return target or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_edges(modules: dict[str, Path]) -> list[Edge]:
    """The edges between the given modules (see the module docstring for the rules)."""
    edges: list[Edge] = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in _imports(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = _resolve(name, is_package, node.level, node.module)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for dst in dict.fromkeys(targets):
                if dst in modules and dst != name:
                    edges.append(Edge(name, dst, path, node.lineno))
    return edges


def _components(nodes: Sequence[str], graph: dict[str, list[str]]) -> list[list[str]]:
    """Strongly connected components (Tarjan, iterative), each in discovery order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for start in nodes:
        if start in index:
            continue
        work: list[tuple[str, int]] = [(start, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = len(index)
                stack.append(v)
                on_stack.add(v)
            succ = graph.get(v, [])
            if i < len(succ):
                work.append((v, i + 1))
                w = succ[i]
                if w not in index:
                    work.append((w, 0))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(comp[::-1])
    return out


def _shortest_cycle(comp: Sequence[str], graph: dict[str, list[str]]) -> list[str]:
    """A shortest cycle inside one component, as [m0, m1, ..., m0]."""
    members = set(comp)
    best: list[str] = []
    for start in sorted(comp):
        prev: dict[str, str] = {}
        queue = deque([start])
        found = False
        while queue and not found:
            v = queue.popleft()
            for w in graph.get(v, []):
                if w not in members:
                    continue
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(prev[path[-1]])
                    cycle = [start, *reversed(path[:-1]), start]
                    if not best or len(cycle) < len(best):
                        best = cycle
                    found = True
                    break
                if w not in prev and w != start:
                    prev[w] = v
                    queue.append(w)
    return best


@dataclass(frozen=True)
class Cycle:
    """A group of modules that import each other and one shortest cycle through them."""

    modules: tuple[str, ...]
    edges: tuple[Edge, ...]


def find_cycles(roots: Sequence[Path]) -> list[Cycle]:
    """One shortest cycle per group of modules that import each other (strongly connected)."""
    modules = modules_under(roots)
    edges = import_edges(modules)
    graph: dict[str, list[str]] = {}
    where: dict[tuple[str, str], Edge] = {}
    for e in edges:
        if (e.src, e.dst) not in where:
            graph.setdefault(e.src, []).append(e.dst)
            where[(e.src, e.dst)] = e
    cycles = []
    for comp in _components(sorted(modules), graph):
        if len(comp) < 2:
            continue
        ring = _shortest_cycle(comp, graph)
        cycles.append(Cycle(tuple(sorted(comp)), tuple(where[(a, b)] for a, b in zip(ring, ring[1:]))))
    return cycles


def format_cycle(cycle: Cycle, base: Path) -> str:
    """``a -> b (a.py:3) -> a (b.py:7)``, and the other modules of the group if any."""

    def rel(p: Path) -> str:
        try:
            return str(p.resolve().relative_to(base.resolve()))
        except ValueError:
            return str(p)

    e = cycle.edges
    text = e[0].src + "".join(f" -> {x.dst} ({rel(x.path)}:{x.line})" for x in e)
    others = sorted(set(cycle.modules) - {x.src for x in e})
    return text + (f"; in the same group: {', '.join(others)}" if others else "")


def main(argv: Sequence[str] | None = None) -> int:
    here = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "roots",
        nargs="*",
        type=Path,
        help="package directories or files (default: tire_enveloping/ of this repository)",
    )
    args = ap.parse_args(argv)
    roots = args.roots or [here / "tire_enveloping"]
    for r in roots:
        if not r.exists():
            print(f"check_import_cycles: {r}: no such file or directory", file=sys.stderr)
            return 2
    try:
        cycles = find_cycles(roots)
    except SyntaxError as e:
        print(f"check_import_cycles: {e.filename}:{e.lineno}: syntax error: {e.msg}", file=sys.stderr)
        return 2
    names = ", ".join(str(r) for r in roots)
    if not cycles:
        print(f"import cycles in {names}: 0")
        return 0
    print(f"import cycles in {names}: {len(cycles)}")
    for i, c in enumerate(cycles, 1):
        print(f"  {i}. {format_cycle(c, Path.cwd())}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
