"""Cluster plumbing (issue 7) without a cluster: profiles parse, every job's resource request
covers what the benchmark records measured, numba's pool follows the rule's threads, and the
seeds x pressures x sizes sweep builds its DAG with the expected job count.  The run on a
real SLURM is tests/test_slurm.py."""

import copy
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import base_config, copy_workflow, dry_run, job_stats, merged_config

from mechtemp.config import all_scenes, config_errors, scene_config, sweep_scenes

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"


def job_resources(out: str):
    """(rule, wildcards, threads, priority, resources) of every job in a dry run's listing."""
    jobs, cur = [], None
    for line in out.splitlines():
        if m := re.match(r"\s*(?:local)?rule (\w+):", line):
            cur = {"rule": m.group(1), "wildcards": {}}
            jobs.append(cur)
        elif cur is not None and (m := re.match(r"\s*wildcards: (.*)", line)):
            cur["wildcards"] = dict(re.findall(r"(\w+)=([^,\s]+)", m.group(1)))
        elif cur is not None and (m := re.match(r"\s*threads: (\d+)", line)):
            cur["threads"] = int(m.group(1))
        elif cur is not None and (m := re.match(r"\s*priority: (\S+)", line)):
            cur["priority"] = m.group(1)
        elif cur is not None and (m := re.match(r"\s*resources: (.*)", line)):
            cur.update({k: v for k, v in re.findall(r"(\w+)=([^,]+)", m.group(1))})
    return jobs


@pytest.fixture(scope="module")
def workflow_copy(tmp_path_factory):
    return copy_workflow(tmp_path_factory.mktemp("wf"))


# ------------------------------------------------------------------ profiles
@pytest.mark.slow
@pytest.mark.parametrize("profile", ["slurm", "local"])
def test_profile_parses_and_dry_runs(workflow_copy, profile):
    conf = yaml.safe_load((ROOT / "profiles" / profile / "config.yaml").read_text())
    assert conf["default-resources"]["mem_mb"] > 0 and conf["default-resources"]["runtime"] > 0
    if profile == "slurm":
        assert conf["executor"] == "slurm" and conf["jobs"] > 1 and conf["latency-wait"] > 0
    r, _ = dry_run(workflow_copy, ["results/smoke2d/measurements.csv"], "--profile", f"profiles/{profile}")
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert job_stats(r.stdout)["total"] == 5


# ------------------------------------------------------------------ resources
# Benchmark records (Snakemake benchmark: tsv, one thread on the shared 2-core machine):
# (scene, packing, pressure or None for the packing) -> (wall s, max_rss MB).  paper2d: the
# quasi-static strain-free route (fresh clone of 0ad6f22, 2026-12-17, `perf/run_report.py`).
MEASURED = {
    ("paper2d", "w148", "0.0001"): (109.03, 224.77),
    ("paper2d", "w148", "0.001"): (88.49, 224.75),
    ("paper2d", "w148", "0.01"): (52.16, 224.61),
    ("paper2d", "w148", "0.1"): (90.57, 226.08),
    ("paper2d", "w148", "1"): (27.61, 226.24),
    ("paper2d", "w148", "10"): (9.08, 235.32),
    ("paper2d", "w102", "0.0001"): (67.45, 224.38),
    ("paper2d", "w102", "0.001"): (52.79, 224.52),
    ("paper2d", "w102", "0.01"): (29.21, 224.39),
    ("paper2d", "w102", "0.1"): (39.25, 225.21),
    ("paper2d", "w102", "1"): (15.85, 233.81),
    ("paper2d", "w102", "10"): (7.48, 235.37),
    # paper3d: the quasi-static route (fresh clone of 4cb5709, 2026-12-21)
    ("paper3d", "cube", "0.001"): (2.66, 237.23),
    ("paper3d", "cube", "0.01"): (9.07, 233.76),
    ("paper3d", "cube", "0.1"): (24.18, 226.88),
    ("paper3d", "cube", "1"): (6.62, 230.90),
    ("paper3d", "cube", "10"): (5.84, 238.10),
    ("smoke2d", "a", "0.01"): (3.15, 221.58),
    ("smoke3d", "a", "0.01"): (1.32, 219.04),
    ("paper2d", "w148", None): (1325.37, 265.80),
    ("paper2d", "w102", None): (936.73, 181.75),
    ("paper3d", "cube", None): (121.30, 180.74),
    ("smoke2d", "a", None): (5.03, 207.75),
    ("smoke3d", "a", None): (8.26, 222.46),
}
# The same jobs on a 3.2x slower host (2026-12-16, fresh clones, the w148 jobs beside two other
# jobs on the 2 cores).  paper3d's records there were of the dynamic route; its quasi-static packing
# is checked against SLOW_HOST x its record above instead (the test below).
SLOW_HOST = 3.2
MEASURED_SLOW_HOST = {
    ("paper2d", "w148", None): (1474.43, 263.26),
    ("paper2d", "w148", "1"): (81.23, 225.78),
}


@pytest.mark.slow
def test_requests_cover_the_benchmark_records_with_margin(workflow_copy):
    """runtime >= 2x and mem_mb >= 1.5x what each measured job took (the model's SAFETY is 3
    and 2 over an upper envelope of the same records)."""
    r, _ = dry_run(
        workflow_copy,
        [
            "results/paper2d/measurements.csv",
            "results/paper3d/measurements.csv",
            "results/smoke2d/measurements.csv",
            "results/smoke3d/measurements.csv",
            "results/smoke2d/summary.csv",
            "results/tables/table1.csv",
        ],
    )
    assert r.returncode == 0, r.stderr[-3000:]
    jobs = job_resources(r.stdout)
    checked = 0
    for j in jobs:
        assert int(j["runtime"]) > 0 and int(j["mem_mb"]) > 0, j  # every rule declares both
        if j["rule"] not in ("packing", "compaction"):
            continue
        w = j["wildcards"]
        key = (w["scene"], w["packing"], w.get("pressure"))
        for records in (MEASURED, MEASURED_SLOW_HOST):
            if key in records:
                wall, rss = records[key]
                assert int(j["runtime"]) * 60 >= 2 * wall, (key, j["runtime"], wall)
                assert int(j["mem_mb"]) >= 1.5 * rss, (key, j["mem_mb"], rss)
                checked += 1
    assert checked == len(MEASURED) + len(MEASURED_SLOW_HOST)
    (cube,) = [j for j in jobs if j["rule"] == "packing" and j["wildcards"]["scene"] == "paper3d"]
    assert int(cube["runtime"]) * 60 >= 2 * SLOW_HOST * MEASURED[("paper3d", "cube", None)][0]
    # from the quasi-static start the lowest load asks for more than the 1-unit compaction, but
    # not the hours the dynamic start needed
    req = {
        (j["wildcards"]["packing"], j["wildcards"]["pressure"]): int(j["runtime"])
        for j in jobs
        if j["rule"] == "compaction" and j["wildcards"]["scene"] == "paper2d"
    }
    assert req[("w148", "1")] < req[("w148", "0.0001")] < 60


def test_useful_threads_follow_the_engine_threshold():
    """One thread where the FIRE step is serial, more where it runs in blocks."""
    from mechtemp.dem.fire_kernels import PARALLEL_ABOVE, n_blocks, useful_threads

    assert useful_threads(11_112) == 1 and n_blocks(PARALLEL_ABOVE - 1) == 1
    assert useful_threads(PARALLEL_ABOVE) > 1 and n_blocks(PARALLEL_ABOVE) > 1
    assert useful_threads(10**6) >= useful_threads(10**5) > 1


@pytest.mark.slow
def test_large_scenes_ask_for_more_threads(workflow_copy):
    """A scene of 40,000 disks asks the scheduler for several threads per compaction (capped
    by --cores), the paper's sizes for one."""
    from mechtemp.dem.fire_kernels import useful_threads

    big = {"packings": {"a": {"n_grains": 40_000, "width": [230.0], "seed": 11}}}
    override = {"scenes": {"smoke2d": big, "smoke2d_unload": big}}
    r, _ = dry_run(workflow_copy, ["results/smoke2d/measurements.csv"], "--cores", "8", override=override)
    assert r.returncode == 0, r.stderr[-3000:]
    comps = [j for j in job_resources(r.stdout) if j["rule"] == "compaction"]
    assert comps and all(j.get("threads", 1) == useful_threads(40_000) for j in comps), comps[:2]
    r, _ = dry_run(workflow_copy, ["results/paper2d/measurements.csv"], "--cores", "8")
    comps = [j for j in job_resources(r.stdout) if j["rule"] == "compaction"]
    assert comps and all(j.get("threads", 1) == 1 for j in comps)


@pytest.mark.slow
def test_numba_pool_follows_the_snakemake_jobs_threads():
    code = (
        "import __main__\n"
        "class S: threads = {t}\n"
        "{assign}"
        "import mechtemp.dem.compaction, numba\n"
        "print(numba.config.NUMBA_NUM_THREADS, numba.get_num_threads())\n"
    )
    env_free = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_NUM_THREADS"}
    run = lambda src: subprocess.run(
        [sys.executable, "-c", src],
        capture_output=True,
        text=True,  # noqa: E731
        env=env_free,
        timeout=120,
    )
    r = run(code.format(t=3, assign="__main__.snakemake = S()\n"))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["3", "3"]  # more than this machine's 2 cores: the job's value, not the default
    r = run(code.format(t=3, assign=""))  # not a Snakemake job: numba's own default
    import numba

    assert r.stdout.split()[0] == str(numba.config.NUMBA_DEFAULT_NUM_THREADS)


# ------------------------------------------------------------------ sweeps


def test_sweep_scenes_multiply_seeds_and_sizes():
    cfg = base_config()
    sw = cfg["sweeps"]["sweep2d"]
    scenes = sweep_scenes(cfg)
    assert sorted(scenes) == sorted(f"sweep2d_{s}" for s in sw["sizes"])
    for size, sz in sw["sizes"].items():
        sc = scenes[f"sweep2d_{size}"]
        assert len(sc["packings"]) == sw["seeds"]["count"]
        assert {p["seed"] for p in sc["packings"].values()} == set(
            range(sw["seeds"]["first"], sw["seeds"]["first"] + sw["seeds"]["count"])
        )
        assert {p["n_grains"] for p in sc["packings"].values()} == {sz["n_grains"]}
        assert sc["pressures"] == sw["pressures"] and sc["dim"] == sw["dim"]
    # every generated scene passes the scene schema and the cross-field checks
    plain = {k: v for k, v in cfg.items() if k != "sweeps"}
    plain["scenes"] = {**cfg["scenes"], **scenes}
    assert config_errors(plain, SCHEMA) == []


@pytest.mark.slow
def test_thousand_job_sweep_dag_builds_fast(workflow_copy):
    """3 sizes x 60 seeds x 5 pressures: 180 packings, 900 compactions, 4 analysis jobs per
    size and the pooled table = 1,093 jobs.  (The dry run's wall time is printed, not asserted.)"""
    override = {"sweeps": {"sweep2d": {"seeds": {"first": 5000, "count": 60}}}}
    r, t = dry_run(workflow_copy, ["results/sweeps/sweep2d/pooled.csv"], override=override)
    assert r.returncode == 0, r.stderr[-3000:]
    stats = job_stats(r.stdout)
    assert stats == {
        "packing": 180,
        "compaction": 900,
        "measurements": 3,
        "histograms": 3,
        "kappa_fit": 3,
        "summary": 3,
        "sweep_pool": 1,
        "total": 1093,
    }
    print(f"\nsnakemake -n for the 1,093-job sweep: {t:.1f} s")


SWEEP_BAD = [
    ({"sweeps": {"sweep2d": {"bogus": 1}}}, "sweeps.sweep2d: Additional properties are not allowed ('bogus'"),
    (
        {"sweeps": {"sweep2d": {"sizes": {"n300": {"n_grains": 300, "width": [15.0], "seed": 3}}}}},
        "sweeps.sweep2d.sizes.n300: Additional properties are not allowed ('seed'",
    ),
    (
        {"sweeps": {"sweep2d": {"seeds": {"first": 1, "count": 0}}}},
        "sweeps.sweep2d.seeds.count: 0 is less than the minimum of 1",
    ),
    ({"sweeps": {"sweep2d": {"pressures": [-1.0]}}}, "sweeps.sweep2d.pressures.0: -1.0 is less than or equal"),
    ({"sweeps": {"sweep2d": {"law": "paper3d"}}}, "sweeps.sweep2d.law: 'paper3d' is a 3D contact law"),
    (
        {"sweeps": {"sweep2d": {"sizes": {"n300": {"n_grains": 300, "width": [15.0, 15.0]}}}}},
        "sweeps.sweep2d.sizes.n300.width: a 2D container needs 1 width(s)",
    ),
    (
        {
            "sweeps": {
                "smoke2d": {
                    "dim": 2,
                    "law": "paper2d",
                    "polydispersity": 0.1,
                    "pressures": [1.0],
                    "seeds": {"first": 1, "count": 1},
                    "sizes": {"unload": {"n_grains": 10, "width": [3.0]}},
                }
            }
        },
        "sweeps.smoke2d.sizes.unload: its scene name smoke2d_unload is already defined under scenes",
    ),
]


@pytest.mark.parametrize("override,message", SWEEP_BAD)
def test_bad_sweep_key_is_named(override, message):
    errors = config_errors(merged_config(override), SCHEMA)
    assert any(message in e for e in errors), errors


@pytest.mark.slow
def test_snakemake_refuses_a_bad_sweep_before_the_dag(workflow_copy):
    r, _ = dry_run(
        workflow_copy,
        ["results/sweeps/sweep2d/pooled.csv"],
        override={"sweeps": {"sweep2d": {"seeds": {"first": 1, "count": 2, "step": 3}}}},
    )
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "sweeps.sweep2d.seeds: Additional properties are not allowed ('step'" in out, out[-2000:]
    assert "Job stats" not in out


@pytest.mark.slow
def test_undefined_sweep_is_named(workflow_copy):
    r, _ = dry_run(workflow_copy, ["results/sweeps/nosuch/pooled.csv"])
    assert r.returncode != 0
    assert "sweep 'nosuch' is not defined" in r.stdout + r.stderr


@pytest.mark.slow
def test_packings_first_then_compactions_longest_first(workflow_copy):
    """On a few cores the job order sets the wall time.  Snakemake ranks ready jobs by priority,
    then by input size, so without priorities a packing (no input) waited until every ready
    compaction had run and the second paper2d packing with its 90-min 1e-4-unit compaction came
    last.  Every packing must outrank every compaction, and a compaction's priority is its
    runtime request (longest first)."""
    r, _ = dry_run(workflow_copy, ["results/paper2d/measurements.csv", "results/paper3d/measurements.csv"])
    assert r.returncode == 0, r.stderr[-3000:]
    jobs = [j for j in job_resources(r.stdout) if j["rule"] in ("packing", "compaction")]
    pri = {id(j): int(j["priority"]) for j in jobs}
    packs = [j for j in jobs if j["rule"] == "packing"]
    comps = [j for j in jobs if j["rule"] == "compaction"]
    assert len(packs) == 3 and len(comps) == 17
    assert min(pri[id(j)] for j in packs) > max(pri[id(j)] for j in comps)
    assert all(pri[id(j)] == int(j["runtime"]) for j in comps)
    # the tolerance study is ready from the start and ranked as a compaction is, so it fills a core
    # beside the paper2d packings rather than running alone at the end
    r, _ = dry_run(workflow_copy, ["results/convergence/dem_error_vs_runtime.csv"])
    (conv,) = [j for j in job_resources(r.stdout) if j["rule"] == "convergence_dem"]
    assert int(conv["priority"]) == int(conv["runtime"]) < min(pri[id(j)] for j in packs)
    top = max(comps, key=lambda j: pri[id(j)])
    # the longest-requested compaction: paper2d's lowest load (the quasi-static 3D ones, 3-24 s, are
    # the shortest: priority at the floor)
    assert (top["wildcards"]["scene"], top["wildcards"]["pressure"]) == ("paper2d", "0.0001")
    assert {pri[id(j)] for j in comps if j["wildcards"]["scene"] == "paper3d"} == {5}


def test_a_sweeps_scenes_are_found_without_changing_the_config():
    """The workflow reads the checked config and never adds to it: scene_config finds a sweep's
    scene by deriving it (mechtemp.config.all_scenes), and the config is left as it was."""
    cfg = base_config()
    before = copy.deepcopy(cfg)
    size = next(iter(cfg["sweeps"]["sweep2d"]["sizes"]))
    assert scene_config(cfg, f"sweep2d_{size}") == sweep_scenes(cfg)[f"sweep2d_{size}"]
    assert set(all_scenes(cfg)) == set(cfg["scenes"]) | set(sweep_scenes(cfg))
    assert cfg == before
    with pytest.raises(ValueError, match="the sweeps' scenes"):
        scene_config(cfg, "sweep2d_nosuchsize")


def test_parsing_the_workflow_imports_no_engine_or_study():
    """The rule files' top-level imports stay above the engine and the studies (those are
    imported inside the functions that need them), so a dry run compiles no kernel."""
    heavy = ("mechtemp.dem", "mechtemp.studies")
    for f in [ROOT / "Snakefile", *sorted((ROOT / "workflow" / "rules").glob("*.smk"))]:
        for n, line in enumerate(f.read_text().splitlines(), 1):
            if line.startswith(("from mechtemp", "import mechtemp")):
                module = line.split()[1]
                assert not module.startswith(heavy), f"{f.name}:{n}: {line}"
