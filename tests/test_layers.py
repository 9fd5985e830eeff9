"""The package's layers, checked on its import graph.

Bottom to top: core; theory and measure (independent of each other); dem; analysis; config;
studies.  A module may import from its own subpackage and the layers below, never from a
layer above or a sibling of its own layer: the engine cannot reach into the analysis, nor the
theory into the engine.  Every import counts, also one inside a function.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "mechtemp"
LAYERS = [("core",), ("theory", "measure"), ("dem",), ("analysis",), ("config",), ("studies",)]
RANK = {name: k for k, names in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> set[str]:
    """The ``mechtemp`` modules a file imports, anywhere in it (relative imports resolved)."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] == "mechtemp"}


def layer_of(module: str) -> str | None:
    """The layer of ``mechtemp.<layer>[.x]``; None for the package itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Each import of ``graph`` (module -> imported modules) that goes up or sideways."""
    out = []
    for mod, deps in sorted(graph.items()):
        mine = layer_of(mod)
        for dep in sorted(deps):
            theirs = layer_of(dep)
            if theirs is None or theirs not in RANK:
                continue  # `from mechtemp import __version__`, or a name (not a module) in mechtemp
            if mine is None:  # the package's __init__: only the bottom layer
                if RANK[theirs] != 0:
                    out.append(f"{mod} imports {dep} (the package's __init__ may use core only)")
            elif theirs != mine and RANK[theirs] >= RANK[mine]:
                out.append(
                    f"{mod} (layer {mine}) imports {dep} (layer {theirs}, "
                    f"{'a sibling' if RANK[theirs] == RANK[mine] else 'above'})"
                )
    return out


def package_graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_module_lives_in_a_layer():
    for p in PACKAGE.rglob("*.py"):
        mod = module_name(p)
        assert mod == "mechtemp" or layer_of(mod) in RANK, f"{p.relative_to(PACKAGE)} is in no layer {sorted(RANK)}"
    assert set(RANK) == {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} | {"config"}


def test_no_import_goes_up_or_sideways():
    graph = package_graph()
    assert len(graph) > 30 and sum(map(len, graph.values())) > 100  # the graph was read
    assert violations(graph) == []


@pytest.mark.parametrize(
    "graph, expected",
    [
        ({"mechtemp.dem.forces": {"mechtemp.analysis.fit"}}, "above"),
        ({"mechtemp.theory.maxent": {"mechtemp.measure.network"}}, "a sibling"),
        ({"mechtemp": {"mechtemp.dem.forces"}}, "core only"),
    ],
)
def test_the_check_finds_a_bad_import(graph, expected):
    (v,) = violations(graph)
    assert expected in v


def test_the_check_allows_imports_down_and_within():
    graph = {
        "mechtemp.studies.sensitivity": {"mechtemp.dem.deposition", "mechtemp.config", "mechtemp.core.io"},
        "mechtemp.dem.compaction": {"mechtemp.dem.forces", "mechtemp.measure.network"},
        "mechtemp.measure.order": {"mechtemp.measure.network"},
    }
    assert violations(graph) == []


def test_relative_imports_are_resolved(tmp_path, monkeypatch):
    pkg = tmp_path / "mechtemp" / "dem"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .forces import x\n")
    (pkg / "forces.py").write_text("from ..analysis import fit\nfrom . import contact\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", tmp_path / "mechtemp")
    assert imports_of(pkg / "forces.py") == {
        "mechtemp.analysis",
        "mechtemp.analysis.fit",
        "mechtemp.dem",
        "mechtemp.dem.contact",
    }
    assert "mechtemp.dem.forces" in imports_of(pkg / "__init__.py")
