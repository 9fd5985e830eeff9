"""Reruns that mean what they say.

A compaction's checkpoint is keyed on exactly what determines its trajectory, so raising
engine.max_iter or changing a log / history / checkpoint interval resumes, while other engine
code or other physics never does.  Through Snakemake on the smoke2d scene: a cosmetic config
edit reruns no packing or compaction, an edit of the contact-law code reruns every one of them,
an edit of the figure code only the figures; every file a rule writes is declared; the lint
is clean but for the documented exception; quick rules run locally under the SLURM profile.
"""

import copy
import dataclasses
import re
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import ROOT, copy_workflow, dry_run, jammed_gas, job_stats, run_snakemake

from mechtemp.core import provenance
from mechtemp.dem import compaction as CP
from mechtemp.dem.contact import PAPER2D

ES = 0.5494505494505495


# ------------------------------------------------------------------ defaults
def test_engine_defaults_are_the_schemas():
    """CompactionParams and the config schema's engine block give the same defaults."""
    schema = yaml.safe_load((ROOT / "workflow/schemas/config.schema.yaml").read_text())
    engine = schema["properties"]["engine"]["properties"]
    fields = {f.name: f.default for f in dataclasses.fields(CP.CompactionParams)}
    assert {k: v["default"] for k, v in engine.items()} == {k: fields[k] for k in engine}
    assert set(fields) - set(engine) == {"sort_above"}  # the one setting that is not a config key
    assert set(CP.RUN_CONTROL) < set(engine)


# ------------------------------------------------------------------ checkpoint key
def test_trajectory_key_holds_what_sets_the_trajectory_and_nothing_else():
    rng = np.random.default_rng(1)
    x, r = rng.uniform(0, 5, (20, 2)), rng.uniform(0.4, 0.6, 20)
    lo, hi = np.zeros(2), np.full(2, 5.0)
    kw = dict(pressure=5e-3, law=PAPER2D, Es=ES)
    prm = CP.CompactionParams()
    key = CP.trajectory_key(x, r, lo, hi, params=prm, **kw)
    # run control: same key
    for change in (
        {"max_iter": 10},
        {"log_every": 7},
        {"history_every": 3},
        {"checkpoint_every": 5},
        {"overlap_warn": 0.5},
    ):
        assert CP.trajectory_key(x, r, lo, hi, params=dataclasses.replace(prm, **change), **kw) == key, change
    # the trajectory: another key
    for change in ({"tol_force": 1e-9}, {"tol_stress": 1e-7}, {"skin": 0.2}, {"sort_above": 10}):
        assert CP.trajectory_key(x, r, lo, hi, params=dataclasses.replace(prm, **change), **kw) != key, change
    for other in ({**kw, "pressure": 5e-4}, {**kw, "law": PAPER2D + 1}, {**kw, "Es": 0.5}):
        assert CP.trajectory_key(x, r, lo, hi, params=prm, **other) != key
    x2 = x.copy()
    x2[3, 1] += 1e-15
    assert CP.trajectory_key(x2, r, lo, hi, params=prm, **kw) != key


def test_stop_at_max_iter_resumes_across_interval_changes_not_across_engine_code(tmp_path, monkeypatch):
    pos, rad, walls = jammed_gas(np.random.default_rng(3), 100, 2)  # 3.4 k FIRE iterations at 5e-4 E
    args, ck = (pos, rad, walls[0::2], walls[1::2]), tmp_path / "ck.npz"
    kw = dict(pressure=5e-4, law=PAPER2D, Es=ES)
    full = CP.compact(*args, params=CP.CompactionParams(history_every=100, log_every=0), **kw)
    assert full.record["converged"] and full.record["iterations"] > 1500
    # stopped at max_iter, with no periodic checkpoint before it: the stop itself checkpoints
    cut = CP.compact(
        *args,
        params=CP.CompactionParams(max_iter=700, history_every=100, log_every=0, checkpoint_every=10**6),
        checkpoint=ck,
        **kw,
    )
    assert cut.record["reason"] == "max_iter" and ck.exists()
    # other engine code: the checkpoint is not used
    real = CP.code_hash
    monkeypatch.setattr(CP, "code_hash", lambda *m: "edited " + real(*m))
    other = CP.compact(*args, params=CP.CompactionParams(history_every=100, log_every=0), checkpoint=ck, **kw)
    assert other.record["resumed_from_iteration"] == 0
    monkeypatch.undo()
    # a larger max_iter and other log / checkpoint intervals: resumes, bit-identical
    resumed = CP.compact(
        *args, params=CP.CompactionParams(history_every=100, log_every=300, checkpoint_every=400), checkpoint=ck, **kw
    )
    assert resumed.record["resumed_from_iteration"] == 700
    assert resumed.record["iterations"] == full.record["iterations"]
    assert np.array_equal(resumed.positions, full.positions)
    assert np.array_equal(resumed.contacts["force"], full.contacts["force"])
    for k in full.history:
        assert np.array_equal(resumed.history[k], full.history[k]), k


# ------------------------------------------------------------------ code versions
def test_code_hash_follows_code_not_comments(tmp_path):
    src = ROOT / "src/mechtemp/theory/work.py"
    text = src.read_text()
    norm = provenance._normalised_source
    f = tmp_path / "m.py"

    def of(t):
        f.write_text(t)
        return norm(f)

    base = of(text)
    assert of(text + "\n# a comment\n\n") == base
    assert of(text.replace('"""', '"""Edited docstring. ', 1)) == base  # the module docstring
    assert of(text + "\nEDITED = 1\n") != base


def test_each_script_depends_on_the_modules_it_imports():
    scripts = ROOT / "workflow/scripts"
    closure = lambda s: set(provenance.module_closure(str(scripts / s)))  # noqa: E731
    engine = {"mechtemp.dem.contact", "mechtemp.dem.forces", "mechtemp.dem.neighbours", "mechtemp.dem.minimize"}
    assert engine | {"mechtemp.dem.compaction"} <= closure("compaction.py")
    assert engine | {"mechtemp.dem.deposition", "mechtemp.dem.integrate"} <= closure("packing.py")
    figure_code = {"mechtemp.analysis.figure_registry", "mechtemp.analysis.figures", "mechtemp.analysis.pictures"}
    assert figure_code <= closure("analysis_figure.py")
    # the figure code reruns the figures only, also where a script reaches the config check
    # (which reads the figure table) through the studies
    for s in sorted(p.name for p in scripts.glob("*.py") if p.name != "analysis_figure.py"):
        assert not figure_code & closure(s), s
    assert not engine & closure("analysis_figure.py")
    assert not provenance.PLUMBING & closure("compaction.py")


# ------------------------------------------------------------------ through Snakemake
# smoke2d, its Fig. 6 and the copy in results/figures, Table I, Fig. 1, the table disagreements
TARGETS = [
    "results/smoke2d/summary.csv",
    "results/smoke2d/figures/fig6.png",
    "results/figures/fig6.png",
    "results/tables/table1.csv",
    "results/figures/fig1.png",
    "results/tables/table_disagreements.md",
]
SMALL = {"fit": {"n_boot": 40}, "reproduce": ["smoke2d"]}  # 40: the fewest for a 95 % interval


def merged(a, b):
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def workflow_and_package(root):
    """A copy of the workflow and of the mechtemp package (its numba cache included) that the
    test runs with (PYTHONPATH), so that edits of the repository during the test change nothing."""
    shutil.copytree(ROOT / "src/mechtemp", root / "pkg/mechtemp")
    return SimpleNamespace(wd=copy_workflow(root / "wf"), pkg=root / "pkg", env={"PYTHONPATH": str(root / "pkg")})


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    b = workflow_and_package(tmp_path_factory.mktemp("built"))
    r, _ = run_snakemake(b.wd, TARGETS, "-j2", override=SMALL, env=b.env, timeout=1800)  # ~1 min
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    return b


@pytest.mark.slow
def test_every_file_a_rule_writes_is_declared(built):
    r, _ = run_snakemake(built.wd, TARGETS, "--summary", override=SMALL, env=built.env)
    assert r.returncode == 0, r.stderr[-3000:]
    declared = {line.split("\t")[0] for line in r.stdout.splitlines()[1:] if line.strip()}
    written = {str(p.relative_to(built.wd)) for p in (built.wd / "results").rglob("*") if p.is_file()}
    assert written and written <= declared, sorted(written - declared)
    assert any(f.endswith(".csv.json") for f in written) and "results/figures/fig6.png.json" in written
    assert not list((built.wd / "results").rglob("*.checkpoint.npz"))  # deleted once the result is kept


def _rules(r):
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    return {k: v for k, v in job_stats(r.stdout).items() if k != "total"}


# a changed compaction: the smoke scene's three and everything downstream of them
COMPACTIONS = {
    "compaction": 3,
    "measurements": 1,
    "histograms": 1,
    "kappa_fit": 1,
    "summary": 1,
    "scene_figure": 1,
    "paper_figure": 1,
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "edit, expected",
    [
        # run control of the engine: nothing (a finished compaction is what a longer cap would give)
        (
            {
                "engine": {
                    "log_every": 7,
                    "history_every": 10,
                    "checkpoint_every": 11,
                    "max_iter": 10**8,
                    "overlap_warn": 0.2,
                }
            },
            {},
        ),
        # figure axes and options: the figures
        ({"material": {"d_length_units": 4.0}}, {"scene_figure": 1, "paper_figure": 1}),
        ({"figures": {"region_size_d": 20.0}}, {"scene_figure": 1, "paper_figure": 1}),
        # the start of every compaction: every compaction and what depends on it, no packing
        (
            {"scenes": {"smoke2d": {"undo_dilation": True}}},
            COMPACTIONS,
        ),
        # a physics setting of the engine: every compaction and what depends on it, no packing
        (
            {"engine": {"tol_force": 1e-9}},
            COMPACTIONS,
        ),
    ],
)
def test_config_edits_rerun_what_they_change(built, edit, expected):
    assert _rules(dry_run(built.wd, TARGETS, override=merged(SMALL, edit), env=built.env)[0]) == expected


@pytest.mark.slow
def test_undo_dilation_starts_from_the_packing_compressed_back(built, tmp_path):
    """The scene key undo_dilation reruns the compactions (not the packing), and the compaction
    records the dilation it undid: the packing's own."""
    wd = tmp_path / "wf"
    shutil.copytree(built.wd, wd, symlinks=True)
    edit = merged(SMALL, {"scenes": {"smoke2d": {"undo_dilation": True}}})
    target = "results/smoke2d/compactions/a/p1.nc"
    r, _ = run_snakemake(wd, [target], "-j1", override=edit, env=built.env)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert job_stats(r.stdout + r.stderr) == {"compaction": 1, "total": 1}
    dilation = xr.open_dataset(wd / "results/smoke2d/packings/a.nc").attrs["dilation"]
    with xr.open_dataset(wd / target) as ds:
        assert 0 < dilation < 1e-4 and ds.attrs["undone_dilation"] == dilation
        assert ds.attrs["converged"] in (1, True)


@pytest.mark.slow
def test_the_same_config_with_its_keys_in_another_order_reruns_nothing(built, tmp_path):
    """config.yaml as yaml.safe_dump writes it (every mapping's keys sorted, comments dropped,
    numbers reformatted: 1.0e-4 -> 0.0001) and the override's keys reversed: the same values, so
    no job (params are compared by value, workflow/rules/common.smk's canonical)."""
    wd = tmp_path / "wf"
    shutil.copytree(built.wd, wd, symlinks=True)
    cfg_file = wd / "config/config.yaml"
    text = cfg_file.read_text()
    cfg_file.write_text(yaml.safe_dump(yaml.safe_load(text)))
    assert cfg_file.read_text() != text

    def reversed_keys(d):
        return {k: reversed_keys(d[k]) if isinstance(d[k], dict) else d[k] for k in reversed(list(d))}

    assert _rules(dry_run(wd, TARGETS, override=reversed_keys(SMALL), env=built.env)[0]) == {}


DEM = {"packing": 1, **COMPACTIONS}


@pytest.mark.slow
@pytest.mark.parametrize(
    "module, change, expected",
    [
        ("dem/contact.py", "\nEDITED = True\n", DEM),  # the contact laws: every packing and compaction
        ("analysis/figures.py", "\nEDITED = True\n", {"scene_figure": 1, "paper_figure": 1}),
        ("dem/forces.py", "\n# a comment, not code\n", {}),
        ("core/io.py", "\nEDITED = True\n", {}),  # plumbing: writes results, computes none
    ],
)
def test_code_edits_rerun_exactly_what_they_can_change(built, tmp_path, module, change, expected):
    pkg = tmp_path / "pkg"
    shutil.copytree(built.pkg / "mechtemp", pkg / "mechtemp", ignore=shutil.ignore_patterns("__pycache__"))
    assert (pkg / "mechtemp" / module).is_file()
    with open(pkg / "mechtemp" / module, "a") as fh:
        fh.write(change)
    r, _ = dry_run(built.wd, TARGETS, override=SMALL, env={"PYTHONPATH": str(pkg)})
    assert _rules(r) == expected


@pytest.mark.slow
def test_compaction_stopped_at_max_iter_resumes_with_a_larger_one(tmp_path):
    """smoke2d at 0.01 units (~24 k FIRE iterations) with max_iter 2000 fails and keeps its
    checkpoint; rerun with the default cap and other intervals, it resumes from iteration 2000
    and ends bit-identical to an uninterrupted run."""
    b = workflow_and_package(tmp_path)
    wd, target = b.wd, "results/smoke2d/compactions/a/p0.01.nc"
    out, ck = wd / target, wd / "results/smoke2d/compactions/a/.p0.01.checkpoint.npz"
    r, _ = run_snakemake(wd, [target], "-j1", override={"engine": {"max_iter": 2000, "log_every": 500}}, env=b.env)
    assert r.returncode != 0 and not out.exists()
    log_text = (wd / "logs/compaction/smoke2d-a-p0.01.log").read_text()
    assert "did not converge (max_iter) after 2000 iterations" in log_text
    with np.load(ck) as z:
        assert int(z["it"]) == 2000
    r, _ = run_snakemake(
        wd, [target], "-j1", override={"engine": {"checkpoint_every": 5000, "log_every": 3000}}, env=b.env
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    resumed = xr.load_dataset(out)
    assert resumed.attrs["resumed_from_iteration"] == 2000 and not ck.exists()
    r, _ = run_snakemake(wd, [target], "-j1", "--forcerun", "compaction", env=b.env)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    fresh = xr.load_dataset(out)
    assert fresh.attrs["resumed_from_iteration"] == 0
    assert fresh.attrs["iterations"] == resumed.attrs["iterations"] > 2000
    assert set(fresh.data_vars) == set(resumed.data_vars)
    for v in fresh.variables:
        assert np.array_equal(fresh[v].values, resumed[v].values), v


@pytest.mark.slow
def test_lint_reports_only_the_documented_exception(tmp_path):
    """No conda environment or container per rule is a choice (docs/dependencies.md)."""
    wd = copy_workflow(tmp_path / "wf")
    r, _ = run_snakemake(wd, [], "--lint")
    lints = re.findall(r"^    \* (.+?):?$", r.stderr + r.stdout, re.M)
    assert lints, (r.stdout + r.stderr)[-3000:]
    assert set(lints) == {"Specify a conda environment or container for each rule."}, set(lints)


QUICK = {
    "summary",
    "paper_figure",
    "comparison",
    "comparison_pair",
    "sweep_pool",
    "theory_table",
    "theory_disagreements",
    "theory_figure",
    "theory_convergence",
}


@pytest.mark.slow
def test_quick_rules_run_on_the_submitting_node_under_slurm(tmp_path):
    """The Snakefile's localrules are the quick rules, and they are rules of the workflow (a
    dry run shows no local/remote decision, so the list is read from the Snakefile)."""
    block = re.search(r"^localrules:\n((?:    \w+,\n)+)", (ROOT / "Snakefile").read_text(), re.M)
    assert set(re.findall(r"\w+", block.group(1))) == QUICK
    wd = copy_workflow(tmp_path / "wf")
    r, _ = run_snakemake(wd, [], "--list-rules", "--profile", "profiles/slurm")
    assert r.returncode == 0 and "not present in the Snakefile" not in r.stderr, r.stderr[-3000:]
    assert QUICK < set(r.stdout.split())


@pytest.mark.slow
def test_file_names_outside_the_wildcard_constraints_match_no_rule(tmp_path):
    wd = copy_workflow(tmp_path / "wf")
    r, _ = dry_run(wd, ["results/smoke2d/compactions/a/b/p1.nc"])  # packing "a/b"
    assert r.returncode != 0 and "MissingRuleException" in r.stderr + r.stdout, r.stderr[-2000:]
