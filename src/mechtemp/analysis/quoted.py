"""Numbers quoted in the documentation, checked against (and rewritten from) the results files.

A quoted number carries its source in an HTML comment right after it, invisible on the page::

    κ_MLE 0.296<!-- q: results/boundary.csv | periodic_kappa_mle | dim=2, pressure=0.0001 | .3f -->

The four fields: the results file (a CSV under the repository), the column, the row
(``key=value`` pairs, all of which must hold for exactly one row: numbers compared to 1e-9
relative, text exactly; a value with a comma in double quotes) and the format (a Python format
spec, optionally ``*<factor>`` to scale first, e.g. ``.0f*100`` for a percentage).
:func:`check` lists every quoted number that differs from its source; :func:`rewrite` puts the
source's value in its place.  A source that is not built yet is reported as missing, not as a
mismatch: ``python -m mechtemp.analysis.quoted --require-all README.md docs/*.md`` checks every
number after a full build (``--fix`` rewrites them).  A tag inside inline code is an example,
not a quote.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

#: a number followed by its tag
TAG_RE = re.compile(r"(?P<number>[-+−]?(?:\d[\d,]*\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(?P<tag><!--\s*q:(?P<body>[^>]*?)-->)")

#: the row's ``key=value`` pairs; a value with a comma in double quotes
WHERE_RE = re.compile(r'\s*(\w+)\s*=\s*("[^"]*"|[^,]*)')


@dataclass(frozen=True)
class Quote:
    """One quoted number and where its value comes from.

    Parameters
    ----------
    doc : str
        The document it is quoted in.
    line : int
        Its line (1-based).
    text : str
        The number as written.
    path : str
        The results file, relative to the repository.
    column : str
        The column holding the value.
    where : tuple of (str, str)
        The ``key=value`` pairs selecting the row.
    fmt : str
        The format spec.
    scale : float
        Factor applied before formatting.
    """

    doc: str
    line: int
    text: str
    path: str
    column: str
    where: tuple
    fmt: str
    scale: float = 1.0


def _tags(text: str):
    """The tag matches of ``text`` outside inline code (an example of a tag in backticks is none)."""
    for m in TAG_RE.finditer(text):
        line_start = text.rfind("\n", 0, m.start()) + 1
        if text.count("`", line_start, m.start()) % 2 == 0:
            yield m


def parse(text: str, doc: str = "") -> list[Quote]:
    """Every tagged number of a Markdown text.

    Parameters
    ----------
    text : str
        The document.
    doc : str
        Its name (for messages).

    Returns
    -------
    list of Quote
        In order of appearance.

    Raises
    ------
    ValueError
        If a tag does not have its four fields, naming the document and line.
    """
    out = []
    for m in _tags(text):
        line = text.count("\n", 0, m.start()) + 1
        fields = [f.strip() for f in m["body"].split("|")]
        if len(fields) != 4 or not all(fields[:2]) or not fields[3]:
            raise ValueError(f"{doc}:{line}: a quote tag needs 'q: file | column | key=value, ... | format'")
        pairs = WHERE_RE.findall(fields[2])
        where = tuple((k, v[1:-1] if v.startswith('"') else v.strip()) for k, v in pairs)
        if WHERE_RE.sub("", fields[2]).replace(",", "").strip():
            raise ValueError(f"{doc}:{line}: the row of a quote tag is key=value pairs, got {fields[2]!r}")
        fmt, _, scale = fields[3].partition("*")
        out.append(Quote(doc, line, m["number"], fields[0], fields[1], where, fmt, float(scale) if scale else 1.0))
    return out


def _matches(cell: str, wanted: str) -> bool:
    try:
        return math.isclose(float(cell), float(wanted), rel_tol=1e-9)
    except ValueError:
        return cell == wanted


def source_value(q: Quote, root: str | Path = ".") -> str | None:
    """The quoted number as its source gives it, formatted; None if the file is not built.

    Parameters
    ----------
    q : Quote
        The quote.
    root : str or Path
        The repository.

    Returns
    -------
    str or None
        The formatted value.

    Raises
    ------
    ValueError
        If the column is missing or the row does not select exactly one row.
    """
    path = Path(root) / q.path
    if not path.is_file():
        return None
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if rows and q.column not in rows[0]:
        raise ValueError(f"{q.doc}:{q.line}: {q.path} has no column {q.column!r}")
    hits = [r for r in rows if all(k in r and _matches(r[k], v) for k, v in q.where)]
    if len(hits) != 1:
        raise ValueError(f"{q.doc}:{q.line}: {dict(q.where)} selects {len(hits)} rows of {q.path}, not one")
    return format(float(hits[0][q.column]) * q.scale, q.fmt)


def check(docs, root: str | Path = "."):
    """The quoted numbers that differ from their sources, and those whose source is not built.

    Parameters
    ----------
    docs : iterable of str or Path
        Markdown files.
    root : str or Path
        The repository (results paths are relative to it).

    Returns
    -------
    mismatches : list of str
        ``doc:line: quoted X, <file> gives Y``, one per differing number (or per tag whose
        column or row its file lacks).
    missing : list of str
        ``doc:line: <file> not built``.
    """
    mismatches, missing = [], []
    for doc in docs:
        for q in parse(Path(doc).read_text(), str(doc)):
            try:
                value = source_value(q, root)
            except ValueError as exc:  # no such column or row: the tag or the file is stale
                mismatches.append(str(exc))
                continue
            if value is None:
                missing.append(f"{q.doc}:{q.line}: {q.path} not built")
            elif value != q.text.replace("−", "-"):
                mismatches.append(f"{q.doc}:{q.line}: quoted {q.text}, {q.path} [{q.column}] gives {value}")
    return mismatches, missing


def rewrite(doc: str | Path, root: str | Path = ".") -> int:
    """Put each built source's value in place of its quoted number.

    Parameters
    ----------
    doc : str or Path
        A Markdown file, rewritten in place.
    root : str or Path
        The repository.

    Returns
    -------
    int
        How many numbers changed.
    """
    text = Path(doc).read_text()
    pieces, end, changed = [], 0, 0
    for m, q in zip(list(_tags(text)), parse(text, str(doc))):
        try:
            value = source_value(q, root)
        except ValueError:  # reported by check
            value = None
        if value is not None and value != m["number"]:
            pieces += [text[end : m.start()], value + m["tag"]]
            end, changed = m.end(), changed + 1
    if changed:
        Path(doc).write_text("".join(pieces) + text[end:])
    return changed


def main(argv=None) -> int:
    """Check (or with ``--fix`` rewrite) the quoted numbers of the given documents.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 1 if a number differs (or, with ``--require-all``, a source is not built).
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("docs", nargs="+", help="Markdown files (README.md docs/*.md)")
    ap.add_argument("--root", default=".", help="the repository (default: here)")
    ap.add_argument("--fix", action="store_true", help="rewrite each quoted number from its source")
    ap.add_argument("--require-all", action="store_true", help="a source not built is an error")
    a = ap.parse_args(argv)
    if a.fix:
        for doc in a.docs:
            print(f"{doc}: {rewrite(doc, a.root)} number(s) rewritten")
    mismatches, missing = check(a.docs, a.root)
    for m in mismatches + missing:
        print(m)
    print(f"{len(mismatches)} differ, {len(missing)} not built")
    return 1 if mismatches or (a.require_all and missing) else 0


if __name__ == "__main__":
    sys.exit(main())
