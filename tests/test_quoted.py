"""Numbers quoted in the docs carry their source (mechtemp.analysis.quoted): a quoted number that
differs from its results file is named, a stale tag too, and --fix writes the file's value."""

from pathlib import Path

import pytest

from mechtemp.analysis import quoted

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

CSV = "dim,pressure,kappa,fraction\n2,0.0001,0.29613,0.3107\n2,1.0,0.41,0.2\n3,0.001,0.678,0.1\n"


def tag(column, where, fmt, path="results/t.csv"):
    return f"<!-- q: {path} | {column} | {where} | {fmt} -->"


@pytest.fixture
def repo(tmp_path):
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "t.csv").write_text(CSV)
    return tmp_path


def test_a_number_that_differs_from_its_source_is_named_and_fixed(repo):
    doc = repo / "doc.md"
    k2, k3 = tag("kappa", "dim=2, pressure=1e-4", ".3f"), tag("kappa", "dim=3, pressure=0.001", ".2f")
    pct, absent = tag("fraction", "dim=2, pressure=0.0001", ".0f*100"), tag("kappa", "dim=2", ".1f", "results/no.csv")
    doc.write_text(f"κ 0.296{k2} in 2D, 0.67{k3} in 3D, 31{pct} %, and 1.5{absent} elsewhere.\n")
    mismatches, missing = quoted.check([doc], repo)
    assert mismatches == [f"{doc}:1: quoted 0.67, results/t.csv [kappa] gives 0.68"]
    assert missing == [f"{doc}:1: results/no.csv not built"]
    assert quoted.main([str(doc), "--root", str(repo)]) == 1
    assert quoted.main([str(doc), "--root", str(repo), "--fix"]) == 0  # the missing one is no error
    assert "0.68<!-- q:" in doc.read_text() and quoted.check([doc], repo)[0] == []
    assert quoted.main([str(doc), "--root", str(repo), "--require-all"]) == 1


def test_a_stale_tag_is_named(repo):
    doc = repo / "doc.md"
    doc.write_text(f"0.41{tag('kappa', 'dim=2', '.2f')} and 0.41{tag('theta', 'dim=2, pressure=1', '.2f')}\n")
    mismatches, _ = quoted.check([doc], repo)
    assert "selects 2 rows of results/t.csv, not one" in mismatches[0]
    assert "results/t.csv has no column 'theta'" in mismatches[1]
    with pytest.raises(ValueError, match="needs 'q: file | column"):
        quoted.parse("1.0<!-- q: results/t.csv | kappa -->", "bad.md")


def test_every_tag_of_the_docs_parses_and_names_a_results_table():
    """The shipped docs' tags are well formed; their values are checked after a full build
    (python -m mechtemp.analysis.quoted --require-all README.md docs/*.md)."""
    found = [q for doc in DOCS for q in quoted.parse(doc.read_text(), doc.name)]
    assert found, "README.md quotes the walls-against-periodic numbers with their source"
    for q in found:
        assert q.path.startswith("results/") and q.path.endswith(".csv"), q
        float(q.text.replace("−", "-"))


def test_a_tag_in_inline_code_is_an_example_not_a_quote(repo):
    doc = repo / "doc.md"
    doc.write_text(f"write `0.1{tag('kappa', 'dim=2, pressure=1', '.2f')}` for 0.1{tag('kappa', 'dim=3', '.2f')}\n")
    assert [q.text for q in quoted.parse(doc.read_text())] == ["0.1"]
    assert quoted.rewrite(doc, repo) == 1
    assert doc.read_text().startswith("write `0.1<!--") and "for 0.68<!--" in doc.read_text()


def test_a_row_value_may_hold_a_comma_in_quotes(repo):
    (repo / "results" / "c.csv").write_text('dim,quantity,ours\n2,"kappa_2D, invariant range (MLE)",0.2801\n2,Z,3.9\n')
    q = quoted.parse('0.280<!-- q: results/c.csv | ours | dim=2, quantity="kappa_2D, invariant range (MLE)" | .3f -->')
    assert q[0].where == (("dim", "2"), ("quantity", "kappa_2D, invariant range (MLE)"))
    assert quoted.source_value(q[0], repo) == "0.280"
