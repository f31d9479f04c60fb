"""elgen's static import graph, its circles, and the arrows against the layers of docs/architecture.md.

    python tests/import_graph.py            # the circles and the up-arrows, exit 1 if there are any
    python tests/import_graph.py DIR/elgen  # the same for another tree (e.g. an older commit, git archive)

The graph: one vertex per module of the elgen package (a package is its ``__init__``), one edge for every
``import`` / ``from ... import`` statement that names an elgen module, wherever it stands (module level or
deferred inside a function: a deferred import still ties the two modules together). ``from .pkg import name``
is an edge to the module ``pkg.name`` when that is a module, else to ``pkg``. Imports built from strings at
run time (``importlib.import_module(f"...")``) are not edges.

The layers are read from the table under "## Layers" in docs/architecture.md, so the page and the rule are
one: each row names a layer (numbered from the bottom) and its packages; a module may import from its own
layer and the layers below, never from a layer above.
"""
from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "elgen"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    base = module.split(".") if is_package else module.split(".")[:-1]
    if node.level:
        base = base[:len(base) - (node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))
    return node.module or ""


def import_edges(mods: dict[str, Path] | None = None) -> dict[str, set[str]]:
    """module -> the elgen modules it imports (itself excluded)."""
    mods = modules() if mods is None else mods
    root = next(iter(sorted(mods, key=len)))
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, path in mods.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(m, is_package, node)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            for t in targets:
                while t and t not in mods and "." in t:      # ``import elgen.a.b`` names a module, else its parent
                    t = t.rsplit(".", 1)[0]
                if (t == root or t.startswith(root + ".")) and t in mods and t != m:
                    edges[m].add(t)
    return edges


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative), each sorted."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    counter = 0
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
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
                if len(comp) > 1:
                    found.append(sorted(comp))
    return sorted(found)


def unit(module: str) -> str:
    """The layering unit of a module: its top-level package or module below elgen (``elgen`` for the root)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


@dataclass(frozen=True)
class Layer:
    number: int
    name: str
    units: tuple[str, ...]


def layers(page: Path = ARCHITECTURE) -> list[Layer]:
    """The rows of the table under '## Layers': | number | name | `unit`, `unit`, ... | ... |."""
    text = page.read_text()
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    out = []
    for row in re.findall(r"^\|\s*(\d+)\s*\|\s*([^|]+?)\s*\|([^|]+)\|", section, re.M):
        out.append(Layer(int(row[0]), row[1], tuple(re.findall(r"`([\w.]+)`", row[2]))))
    return sorted(out, key=lambda layer: layer.number)


@dataclass(frozen=True)
class UpArrow:
    source: str          # the importing module
    target: str          # the imported module
    source_layer: int
    target_layer: int


def up_arrows(edges: dict[str, set[str]], rows: list[Layer]) -> list[UpArrow]:
    where = {u: layer.number for layer in rows for u in layer.units}
    out = []
    for src in sorted(edges):
        for dst in sorted(edges[src]):
            a, b = where.get(unit(src)), where.get(unit(dst))
            if a is not None and b is not None and b > a:
                out.append(UpArrow(src, dst, a, b))
    return out


def unplaced(edges: dict[str, set[str]], rows: list[Layer]) -> list[str]:
    """Units of the package that no layer names (each must have its place)."""
    named = {u for layer in rows for u in layer.units}
    return sorted({unit(m) for m in edges} - named)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    package = Path(argv[0]).resolve() if argv else PACKAGE
    edges = import_edges(modules(package))
    rows = layers()
    found, ups, loose = circles(edges), up_arrows(edges, rows), unplaced(edges, rows)
    n_edges = sum(len(v) for v in edges.values())
    print(f"import graph of {package}: {len(edges)} modules, {n_edges} imports; layers from "
          f"{ARCHITECTURE.relative_to(ROOT)}")
    print(f"circles: {len(found)}")
    for comp in found:
        print("  " + " <-> ".join(comp))
    print(f"up-arrows (an import from a higher layer): {len(ups)}")
    for u in ups:
        print(f"  {u.source} (layer {u.source_layer}) -> {u.target} (layer {u.target_layer})")
    if loose:
        print(f"in no layer: {', '.join(loose)}")
    return 1 if found or ups or loose else 0


if __name__ == "__main__":
    sys.exit(main())
