"""Numpydoc docstrings on the public API, checked against the signatures and the code.

Every public function, class and public method of the modules below has a docstring with a
one-line summary and a ``Parameters`` section naming each parameter of its signature and none it
lacks (docs that drifted); a ``Returns`` (or ``Yields``) section when its own body returns (or
yields) a value; and a ``Raises`` section naming every exception its own body raises by name.  A
class names its constructor's parameters under ``Parameters`` or ``Attributes``.  The parser is
the few lines below (section headers underlined with dashes, ``name : type`` entries), so the
test needs nothing beyond the standard library.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import re
import textwrap

import pytest

MODULES = [
    "mechtemp.core.io",
    "mechtemp.core.provenance",
    "mechtemp.core.runtime",
    "mechtemp.core.style",
    "mechtemp.core.units",
    "mechtemp.theory.maxent",
    "mechtemp.theory.report",
    "mechtemp.theory.work",
    "mechtemp.measure",
    "mechtemp.measure.geometry",
    "mechtemp.measure.network",
    "mechtemp.measure.order",
    "mechtemp.measure.packing",
    "mechtemp.measure.stress",
    "mechtemp.analysis.comparison",
    "mechtemp.analysis.export",
    "mechtemp.analysis.figures",
    "mechtemp.analysis.figure_registry",
    "mechtemp.analysis.pictures",
    "mechtemp.analysis.fit",
    "mechtemp.analysis.histogram",
    "mechtemp.analysis.summary",
    "mechtemp.analysis.quoted",
    "mechtemp.dem.contact",
    "mechtemp.dem.laws",
    "mechtemp.dem.laws.dispatch",
    "mechtemp.dem.laws.generate",
    "mechtemp.dem.laws.geometry",
    "mechtemp.dem.neighbours",
    "mechtemp.dem.deposition",
    "mechtemp.dem.settling",
    "mechtemp.dem.arguments",
    "mechtemp.dem.compaction",
    "mechtemp.dem.importers",
    "mechtemp.config",
    "mechtemp.studies.sensitivity",
    "mechtemp.studies.sensitivity_cache",
    "mechtemp.studies.sensitivity_budget",
    "mechtemp.studies.sensitivity_figure",
    "mechtemp.studies.convergence",
]

HEADER = re.compile(r"^-{3,}$")
ENTRY = re.compile(r"^(\*{0,2}[\w.]+(?:\s*,\s*\*{0,2}[\w.]+)*)\s*(?::.*)?$")  # "a, b : type"


def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a docstring: header -> its lines (the summary is under '')."""
    lines = inspect.cleandoc(doc).splitlines()
    out, name = {"": []}, ""
    for k, line in enumerate(lines):
        if k + 1 < len(lines) and HEADER.match(lines[k + 1].strip()) and line.strip():
            name = line.strip()
            out[name] = []
        elif not HEADER.match(line.strip()):
            out[name].append(line)
    return out


def documented_names(lines: list[str]) -> set[str]:
    """The names of the ``name : type`` entries (unindented lines) of a section."""
    names = set()
    for line in lines:
        m = ENTRY.match(line) if line and not line[0].isspace() else None
        if m:
            names.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return names


def own_body(func):
    """The AST nodes of the function's own body (not those of a nested def, lambda or class)."""
    top = ast.parse(textwrap.dedent(inspect.getsource(func))).body[0]
    stack = list(ast.iter_child_nodes(top))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def returns_value(func) -> tuple[bool, bool]:
    """(has ``return <value>`` other than ``return None``, has a yield) in the function's own body."""
    nodes = list(own_body(func))
    ret = any(
        isinstance(n, ast.Return)
        and n.value is not None
        and not (isinstance(n.value, ast.Constant) and n.value.value is None)
        for n in nodes
    )
    return ret, any(isinstance(n, (ast.Yield, ast.YieldFrom)) for n in nodes)


def raised(func) -> set[str]:
    """Exception classes the function's own body raises by name (``raise X(...)``; not a bare re-raise)."""
    out = set()
    for n in own_body(func):
        if isinstance(n, ast.Raise) and n.exc is not None:
            exc = n.exc.func if isinstance(n.exc, ast.Call) else n.exc
            out.add(ast.unparse(exc).split(".")[-1])
    return out


def signature_names(func, *, drop_first: bool) -> list[str]:
    params = list(inspect.signature(func).parameters.values())
    return [p.name for p in params[1 if drop_first else 0 :]]


def problems_of_function(func, where: str, *, method: bool = False) -> list[str]:
    """What the docstring of ``func`` lacks or claims wrongly, as readable lines."""
    doc = func.__doc__
    if not doc or not doc.strip():
        return [f"{where}: no docstring"]
    secs = sections(doc)
    out = []
    if not secs[""] or not secs[""][0].strip():
        out.append(f"{where}: no one-line summary")
    wanted = signature_names(func, drop_first=method)
    if wanted and "Parameters" not in secs:
        out.append(f"{where}: no Parameters section (signature: {', '.join(wanted)})")
    have = documented_names(secs.get("Parameters", []))
    missing = [n for n in wanted if n not in have and "Parameters" in secs]
    if missing:
        out.append(f"{where}: Parameters lacks {', '.join(missing)}")
    extra = sorted(have - set(wanted))
    if extra:
        out.append(f"{where}: Parameters names {', '.join(extra)}, not in the signature")
    ret, yld = returns_value(func)
    if ret and "Returns" not in secs and "Yields" not in secs:
        out.append(f"{where}: returns a value but has no Returns section")
    if yld and "Yields" not in secs:
        out.append(f"{where}: yields but has no Yields section")
    undocumented = sorted(raised(func) - {n.split(".")[-1] for n in documented_names(secs.get("Raises", []))})
    if undocumented:
        out.append(f"{where}: raises {', '.join(undocumented)} but its Raises section does not say so")
    return out


def problems_of_class(cls, where: str) -> list[str]:
    """The class docstring names every constructor parameter (Parameters or Attributes); then
    each public method, static method, class method and property is checked."""
    doc = cls.__doc__
    if not doc or not doc.strip():
        return [f"{where}: no docstring"]
    out = []
    secs = sections(doc)
    if not issubclass(cls, BaseException):  # an exception takes its message
        wanted = signature_names(cls, drop_first=False)
        have = documented_names(secs.get("Parameters", []) + secs.get("Attributes", []))
        missing = [n for n in wanted if n not in have]
        if missing:
            out.append(f"{where}: Parameters/Attributes lacks {', '.join(missing)}")
        extra = sorted(documented_names(secs.get("Parameters", [])) - set(wanted))
        if extra:
            out.append(f"{where}: Parameters names {', '.join(extra)}, not in the signature")
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, staticmethod):
            out += problems_of_function(member.__func__, f"{where}.{name}")
        elif isinstance(member, classmethod):
            out += problems_of_function(member.__func__, f"{where}.{name}", method=True)
        elif isinstance(member, property):  # documented like an attribute: a summary line
            if not (member.fget.__doc__ or "").strip():
                out.append(f"{where}.{name}: no docstring")
        elif inspect.isfunction(member):
            out += problems_of_function(member, f"{where}.{name}", method=True)
    return out


def public_objects(modname: str):
    """(qualified name, object) of each public function and class defined in the module."""
    mod = importlib.import_module(modname)
    for name, obj in sorted(vars(mod).items()):
        if name.startswith("_"):
            continue
        # a numba dispatcher documents its Python function; a cache or decorator, the function it wraps
        func = getattr(obj, "py_func", obj)
        func = inspect.unwrap(func) if callable(func) and not inspect.isclass(func) else func
        if (inspect.isfunction(func) or inspect.isclass(func)) and func.__module__ == modname:
            yield f"{modname}.{name}", func


@pytest.mark.parametrize("modname", MODULES)
def test_public_api_is_documented(modname):
    problems = []
    for where, obj in public_objects(modname):
        problems += problems_of_class(obj, where) if inspect.isclass(obj) else problems_of_function(obj, where)
    assert not problems, "\n".join(problems)


def test_every_listed_module_has_public_objects():
    assert all(list(public_objects(m)) for m in MODULES if m != "mechtemp.measure")


_BAD = """
def stress(positions, forces, volume=1.0):
    \"\"\"The stress tensor.

    Parameters
    ----------
    positions : ndarray, shape (n, dim)
        Grain centres, in d.
    radius : float
        A parameter that no longer exists.
    \"\"\"
    if volume <= 0:
        raise ValueError("volume must be positive")
    return positions.T @ forces / volume
"""

_GOOD = """
def stress(positions, forces, volume=1.0):
    \"\"\"The stress tensor.

    Parameters
    ----------
    positions, forces : ndarray, shape (n, dim)
        Grain centres (in d) and the forces on them (in E d).
    volume : float
        Volume, in d^dim.

    Returns
    -------
    ndarray, shape (dim, dim)
        Stress, in E.

    Raises
    ------
    ValueError
        If ``volume`` is not positive.
    \"\"\"
    if volume <= 0:
        raise ValueError("volume must be positive")
    return positions.T @ forces / volume
"""

_CLASS = """
from dataclasses import dataclass


@dataclass
class Wall:
    \"\"\"A wall.

    Attributes
    ----------
    axis : int
        Its normal.
    \"\"\"

    axis: int
    position: float

    def area(self, box):
        return 1.0
"""


def _load(source: str, tmp_path, name: str, what: str):
    """``what`` of the module written from ``source`` (a real file, so that inspect finds its source)."""
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(source))
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return getattr(mod, what)


def test_checker_flags_a_drifted_docstring(tmp_path):
    text = "\n".join(problems_of_function(_load(_BAD, tmp_path, "bad_doc", "stress"), "stress"))
    assert "Parameters lacks forces, volume" in text
    assert "Parameters names radius, not in the signature" in text
    assert "returns a value but has no Returns section" in text
    assert "raises ValueError but its Raises section does not say so" in text
    assert problems_of_function(_load(_GOOD, tmp_path, "good_doc", "stress"), "stress") == []


def test_checker_flags_a_class_and_its_methods(tmp_path):
    problems = problems_of_class(_load(_CLASS, tmp_path, "bad_class", "Wall"), "Wall")
    assert problems == ["Wall: Parameters/Attributes lacks position", "Wall.area: no docstring"]


def test_checker_knows_bare_returns_and_generators():
    def nothing(x):
        """Nothing.

        Parameters
        ----------
        x : float
            Ignored.
        """
        if x:
            return
        return None

    def count(n):
        """Count.

        Parameters
        ----------
        n : int
            How far.
        """
        yield from range(n)

    def undocumented(x):
        return x

    assert returns_value(nothing) == (False, False) and problems_of_function(nothing, "nothing") == []
    assert problems_of_function(count, "count") == ["count: yields but has no Yields section"]
    assert problems_of_function(undocumented, "undocumented") == ["undocumented: no docstring"]
