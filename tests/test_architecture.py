"""The house rule of docs/architecture.md on elgen's import graph: no circle among the modules, no import from a
higher layer, every package in a layer. And the graph tool itself on a small package of its own."""
from __future__ import annotations

import pytest

from import_graph import circles, import_edges, layers, modules, unit, unplaced, up_arrows


@pytest.fixture(scope="module")
def graph():
    return import_edges()


def test_no_import_circle(graph):
    assert circles(graph) == []


def test_no_import_from_a_higher_layer(graph):
    rows = layers()
    assert [r.number for r in rows] == list(range(1, len(rows) + 1))
    assert up_arrows(graph, rows) == []


def test_every_package_has_one_layer(graph):
    rows = layers()
    named = [u for r in rows for u in r.units]
    assert len(named) == len(set(named))
    assert unplaced(graph, rows) == []
    assert set(named) <= {unit(m) for m in graph}          # the page names nothing that is not there


def test_the_circles_the_issue_named_are_gone(graph):
    for a, b in [("elgen.control.law", "elgen.control.constant_gain"), ("elgen.design.result",
                                                                          "elgen.design.constant_gain")]:
        assert b not in graph[a]
    assert not any(t.startswith("elgen.design") for m, ts in graph.items() if m.startswith("elgen.proof")
                   for t in ts)
    assert not any(m.startswith("elgen.bench") for ts in graph.values() for m in ts if not m.startswith("elgen.bench"))
    assert not any(m.startswith("elgen.sim.bench") for m in graph)                # the benchmarks left sim/


def _package(tmp_path, files: dict[str, str]):
    for name, text in files.items():
        path = tmp_path / "pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return modules(tmp_path / "pkg")


def test_graph_tool_sees_deferred_relative_and_absolute_imports(tmp_path):
    mods = _package(tmp_path, {
        "__init__.py": "",
        "a/__init__.py": "from .x import thing\n",
        "a/x.py": "def f():\n    from ..b import y\n",
        "b/__init__.py": "",
        "b/y.py": "import pkg.a.x\nimport os\n",
        "c.py": "from . import a\nfrom .b import y, not_a_module\n",
    })
    edges = import_edges(mods)
    assert edges["pkg.a"] == {"pkg.a.x"}
    assert edges["pkg.a.x"] == {"pkg.b.y"}                   # deferred import inside a function
    assert edges["pkg.b.y"] == {"pkg.a.x"}
    assert edges["pkg.c"] == {"pkg.a", "pkg.b.y", "pkg.b"}
    assert circles(edges) == [["pkg.a.x", "pkg.b.y"]]
