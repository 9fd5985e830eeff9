"""The user-facing docs point at things that exist.

README.md, config/README.md and docs/*.md name files (``src/...``, ``workflow/...``,
``config/...``, ``docs/...``, ``tests/...``, ``perf/...``, ``profiles/...``), link to each
other (``[text](file#anchor)``), name code by its dotted path
(``mechtemp.dem.compaction.trajectory_key``) and modules by their file name alone
(``contact.py``).  Each must exist: a path on disk (``{a,b}`` alternatives, ``[x]`` optional
parts, ``*`` globs and ``{scene}`` / ``<name>`` placeholders each matching at least one file),
a link target with its heading, a dotted name that imports and resolves attribute by
attribute, a bare file name somewhere under src/, workflow/, tests/ or perf/.  A renamed module
or file then fails here instead of leaving the docs pointing at nothing.  A path followed by
"at commit <sha>" names a file that has since left the tree (a script kept in the history): it
must exist at that commit, checked where the clone has the full history.
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", ROOT / "config" / "README.md", *(ROOT / "docs").glob("*.md")])

# A repository path: one of the checked top-level folders, then path characters.  Not part of
# a longer path (``results/config/x`` is no config path) and not a URL.
FOLDERS = "src|workflow|config|docs|tests|perf|profiles"
PATH_RE = re.compile(rf"(?<![\w/.:-])((?:{FOLDERS})/(?:[\w.{{}},*<>/-]|\[[\w.-]*\])*)")
DOTTED_RE = re.compile(r"(?<![\w./-])mechtemp(?:\.[A-Za-z_]\w*)+")
LINK_RE = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
# A file named without its folder (`contact.py`): it must be a module, script, test or benchmark.
BARE_PY_RE = re.compile(r"`([A-Za-z_]\w*\.py)`")
PY_FOLDERS = ("src", "workflow", "tests", "perf")
# "`perf/x.py` at commit 25eb81c": the file is in the history, not in the tree.
AT_COMMIT_RE = re.compile(r"`?\)?\s+at\s+commit\s+([0-9a-f]{7,40})\b")


def _alternatives(pattern: str) -> list[str]:
    """``a/{b,c}/d`` -> [a/b/d, a/c/d]; ``a[_x]`` -> [a, a_x]; a brace without a comma (a
    placeholder such as ``{scene}``) and ``<name>`` become ``*``."""
    parts = re.split(r"(\{[^{}]*\}|\[[^\[\]]*\])", pattern)
    choices = []
    for part in parts:
        if part.startswith("{") and part.endswith("}"):
            inner = part[1:-1]
            choices.append(inner.split(",") if "," in inner else ["*"])
        elif part.startswith("[") and part.endswith("]"):
            choices.append(["", part[1:-1]])
        else:
            choices.append([re.sub(r"<[^<>]*>", "*", part)])
    return ["".join(c) for c in itertools.product(*choices)]


def path_exists(pattern: str, root: Path = ROOT) -> bool:
    """Every alternative of ``pattern`` matches at least one file or folder under ``root``."""
    for alt in _alternatives(pattern.rstrip("/")):
        if "*" in alt:
            if not any(root.glob(alt)):
                return False
        elif not (root / alt).exists():
            return False
    return True


@cache
def _files_at(commit: str) -> tuple[str, ...] | None:
    """The files of the tree at ``commit``, or None where that cannot be told (no git, a shallow
    clone); an empty tuple for a commit the full history does not have."""

    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)

    try:
        shallow = git("rev-parse", "--is-shallow-repository")
    except OSError:
        return None
    if shallow.returncode != 0 or shallow.stdout.strip() != "false":
        return None
    tree = git("ls-tree", "-r", "--name-only", commit)
    return tuple(tree.stdout.split()) if tree.returncode == 0 else ()


def path_existed(pattern: str, commit: str) -> bool:
    """Every alternative of ``pattern`` matches a file of the tree at ``commit`` (True where the
    history is not there to tell)."""
    files = _files_at(commit)
    if files is None:
        return True
    dirs = {str(Path(f).parent) for f in files}
    for alt in _alternatives(pattern.rstrip("/")):
        if not any(Path(f).match(alt) and f.count("/") == alt.count("/") for f in files) and alt not in dirs:
            return False
    return True


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(md: Path) -> set[str]:
    """The anchors of every heading of ``md`` (code blocks skipped)."""
    out = set()
    in_code = False
    for line in md.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and (m := re.match(r"#{1,6}\s+(.*)", line)):
            out.add(_slug(m.group(1)))
    return out


def dotted_resolves(name: str) -> bool:
    """``name`` is an importable module, or attributes (class fields included) of one."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        module = ".".join(parts[:k])
        try:
            obj = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name is not None and not module.startswith(e.name):
                raise  # the module exists but needs a package that is missing: not a docs problem
            continue
        for attr in parts[k:]:
            fields = {f.name for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else set()
            if hasattr(obj, attr) or attr in fields:
                obj = getattr(obj, attr, None)
            else:
                return False
        return True
    return False


def broken_references(text: str, source: Path | None = None) -> list[str]:
    """Every path, link or dotted name in ``text`` that points at nothing (``source``: the file
    the text is from, against which relative links resolve; the repository root if None)."""
    here = source.parent if source is not None else ROOT
    bad = []
    for m in PATH_RE.finditer(text):
        path = m.group(1).split("#")[0].rstrip(".,;:")
        if at := AT_COMMIT_RE.match(text, m.end()):
            if not path_existed(path, at.group(1)):
                bad.append(f"{path} at commit {at.group(1)}")
        elif not path_exists(path):
            bad.append(path)
    for m in LINK_RE.finditer(text):
        target = m.group(1)
        if re.match(r"[a-z]+:", target):  # https:, mailto:, doi:
            continue
        file, _, anchor = target.partition("#")
        md = (here / file).resolve() if file else source
        if md is None or not md.exists():
            bad.append(target)
        elif anchor and md.suffix == ".md" and anchor not in anchors(md):
            bad.append(target)
    for m in BARE_PY_RE.finditer(text):
        if not any(f.is_file() for folder in PY_FOLDERS for f in (ROOT / folder).rglob(m.group(1))):
            bad.append(m.group(1))
    for m in DOTTED_RE.finditer(text):
        if not dotted_resolves(m.group(0)):
            bad.append(m.group(0))
    return list(dict.fromkeys(bad))


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_reference_exists(doc):
    assert doc.exists(), f"{doc.relative_to(ROOT)} is missing"
    assert broken_references(doc.read_text(), doc) == []


def test_made_up_references_are_caught():
    text = (
        "The law is in `src/mechtemp/dem/contact.py`, not `src/mechtemp/dem/contacts.py`; "
        "rules in `workflow/rules/{dem,nodem}.smk`; see [engine](docs/engine.md#no-such-heading) "
        "and [gone](docs/gone.md); `mechtemp.dem.forces` has no `mechtemp.dem.forces.no_such_kernel`, "
        "and `mechtemp.forces` (the old flat layout) is gone, as is `measure.py`; `minimize.py` stays."
    )
    assert broken_references(text) == [
        "src/mechtemp/dem/contacts.py",
        "workflow/rules/{dem,nodem}.smk",
        "docs/gone.md",
        "docs/engine.md#no-such-heading",
        "measure.py",
        "mechtemp.dem.forces.no_such_kernel",
        "mechtemp.forces",
    ]


def test_real_references_pass():
    text = (
        "`src/mechtemp/measure/` (`src/mechtemp/measure/{geometry,network}.py`), `workflow/rules/*.smk`, "
        "`workflow/scripts/<script>`, `perf/engine_compaction_{2d,3d}[_1e5].md`, "
        "`results/{scene}/figures/fig3.png` (an output: not checked), "
        "[the export](docs/workflow.md#export-ovito-paraview), [config](config/README.md#how-to-override), "
        "`mechtemp.dem.compaction.CompactionParams.sort_above`, `mechtemp.measure`, `contact.py`."
    )
    assert broken_references(text) == []


def test_paths_at_a_commit_are_checked_in_the_history():
    if _files_at("HEAD") is None:
        pytest.skip("no full git history here")
    text = (
        "`perf/probe_press_variants.py` at commit 25eb81c, `perf/protocol_top_cut_{a,b}.csv` at commit\n"
        "d536f6d; `perf/no_such_probe.py` at commit 25eb81c and `perf/probe_press_variants.py` at "
        "commit 1234567 are not."
    )
    assert broken_references(text) == [
        "perf/no_such_probe.py at commit 25eb81c",
        "perf/probe_press_variants.py at commit 1234567",
    ]
