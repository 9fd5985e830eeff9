"""The workflow on a real SLURM (issue 7): a single-node cluster from Debian's packages
(slurmctld + slurmd + munge on localhost) runs the smoke2d scene through
`snakemake --profile profiles/slurm`; every job must go through sbatch and give the same
outputs as a local run (`--profile profiles/local`) of the same targets.

Runs only when asked, since it changes the machine: with CI=true (set by CI systems and by
.ci/run) or MECHTEMP_TEST_SLURM=1; a plain `pytest` skips it.  Then it installs slurmctld,
slurmd, slurm-client and munge with apt-get when they are missing and skips only where that
cannot be done (not root, no apt-get, apt-get fails).  The cluster
lives in a temporary directory (state, spool, logs, munge socket and key, free ports); only
/etc/slurm/slurm.conf must be at its default place (the executor plugin's job step drops
SLURM_CONF before calling srun), so an existing one is put back afterwards.  No accounting
database: AccountingStorageType=accounting_storage/none (sacct has nothing to report), so
the plugin polls squeue (MinJobAge=600 s keeps finished jobs visible) and
JobCompType=jobcomp/filetxt records every finished job for the checks below.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

ASKED = os.environ.get("CI", "").lower() in ("true", "1") or os.environ.get("MECHTEMP_TEST_SLURM", "").lower() in (
    "true",
    "1",
)
pytestmark = [
    pytest.mark.slow,
    pytest.mark.slurm,
    pytest.mark.skipif(
        not ASKED,
        reason="real-SLURM test: installs packages and writes "
        "/etc/slurm/slurm.conf, so it runs only with CI=true or "
        "MECHTEMP_TEST_SLURM=1",
    ),
]

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["slurmctld", "slurmd", "slurm-client", "munge"]
BINARIES = ["slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scontrol", "srun", "munged"]
SLURM_CONF = Path("/etc/slurm/slurm.conf")
MARKER = "# written by mechtemp tests/test_slurm.py"
LOCK = Path(tempfile.gettempdir()) / "mechtemp-slurm-test.lock"
TARGETS = ["results/smoke2d/measurements.csv", "results/smoke2d/histograms.nc"]
N_JOBS = 6  # packing, 3 compactions, measurements, histograms
# attributes that differ between any two runs of the same job (creation time, timings, the
# machine and job, hashes of inputs that carry their own creation time, the tree's dirty flag)
RUN_SPECIFIC = {
    "history",
    "wall_time",
    "deposition_wall_time",
    "host",
    "inputs_sha256",
    "code_version",
    "git_dirty",
    "slurm_job_id",
}
RUN_SPECIFIC_COLUMNS = {"wall_time", "wall_time_s"}


def _run(cmd, timeout=600, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def _missing():
    return [b for b in BINARIES if shutil.which(b) is None]


def _install_or_skip():
    if os.name != "posix" or os.geteuid() != 0:
        pytest.skip(
            "SLURM test needs root: it installs slurm-wlm/munge with apt-get when missing and "
            "writes /etc/slurm/slurm.conf (run as root, as CI does)"
        )
    if not _missing():
        return
    if shutil.which("apt-get") is None:
        pytest.skip(f"SLURM test: {', '.join(_missing())} missing and no apt-get to install {PACKAGES}")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    upd = _run(["apt-get", "update", "-qq"], env=env)
    inst = _run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *PACKAGES], env=env)
    if inst.returncode != 0:
        pytest.skip(
            f"SLURM test: `apt-get install {' '.join(PACKAGES)}` failed (exit {inst.returncode}); "
            f"apt-get update said: {upd.stderr.strip()[-500:]!r}; install said: "
            f"{(inst.stderr or inst.stdout).strip()[-1000:]!r}"
        )
    assert not _missing(), f"installed {PACKAGES} but {_missing()} still not on PATH"


def _free_ports(n):
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _slurm_conf(d: Path, node_line: str, node: str, ports) -> str:
    return f"""{MARKER}: a single-node test cluster in {d}
ClusterName=mechtemp
SlurmctldHost={node}(127.0.0.1)
SlurmctldPort={ports[0]}
SlurmdPort={ports[1]}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/munge/munge.socket
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc={d}/jobcomp.txt
MinJobAge=600
ReturnToService=2
MpiDefault=none
{node_line} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes={node} Default=YES MaxTime=INFINITE State=UP
"""


def _pid(path: Path):
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def _stop(pid, timeout=15.0):
    if pid is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, 15)
    t0 = time.time()
    while time.time() - t0 < timeout:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, 9)


@pytest.fixture(scope="module")
def slurm_cluster():
    """slurmctld + slurmd + munged on localhost; yields the cluster directory (jobcomp.txt)."""
    _install_or_skip()
    t_start = time.time()
    LOCK.touch(exist_ok=True)
    lock = open(LOCK, "w")  # one test cluster per machine at a time (it owns /etc/slurm/slurm.conf)
    fcntl.flock(lock, fcntl.LOCK_EX)
    d = Path(tempfile.mkdtemp(prefix="mechtemp-slurm-"))
    os.chmod(d, 0o755)
    for sub in ("state", "spool", "log"):
        (d / sub).mkdir()
    (d / "munge").mkdir(mode=0o755)
    key = d / "munge" / "munge.key"
    key.write_bytes(secrets.token_bytes(1024))
    os.chmod(key, 0o600)
    backup = None
    if SLURM_CONF.exists() and MARKER not in SLURM_CONF.read_text():
        backup = SLURM_CONF.read_bytes()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "SBATCH_", "SRUN_"))}
    pids = {}
    try:
        mg = d / "munge"
        r = _run(
            [
                "munged",
                "--force",
                f"--socket={mg}/munge.socket",
                f"--key-file={key}",
                f"--pid-file={mg}/munged.pid",
                f"--log-file={mg}/munged.log",
                f"--seed-file={mg}/munged.seed",
            ]
        )
        assert r.returncode == 0, f"munged failed: {r.stderr}"
        pids["munged"] = mg / "munged.pid"
        node_line = _run(["slurmd", "-C"]).stdout.splitlines()[0].strip()  # this machine's CPUs and memory
        node = re.match(r"NodeName=(\S+)", node_line).group(1)
        SLURM_CONF.parent.mkdir(parents=True, exist_ok=True)
        SLURM_CONF.write_text(_slurm_conf(d, node_line, node, _free_ports(2)))
        for daemon in ("slurmctld", "slurmd"):
            args = [daemon] + (["-N", node] if daemon == "slurmd" else [])
            r = _run(args, env=env)
            pids[daemon] = d / f"{daemon}.pid"
            assert r.returncode == 0, f"{daemon} failed to start: {r.stderr}\n{_logs(d)}"
        t0 = time.time()
        state = ""
        while time.time() - t0 < 90:
            state = _run(["sinfo", "-h", "-N", "-o", "%T"], env=env).stdout.strip()
            if state == "idle":
                break
            time.sleep(1)
        assert state == "idle", f"node never became idle (sinfo: {state!r})\n{_logs(d)}"
        print(f"\nSLURM test cluster up in {time.time() - t_start:.1f} s (install included)")
        yield d
    finally:
        if "slurmctld" in pids:
            _run(["scontrol", "shutdown"], env=env, timeout=30)  # slurmctld and slurmd
        for name in ("slurmd", "slurmctld", "munged"):  # only the daemons this fixture started
            if name in pids:
                _stop(_pid(pids[name]))
        if backup is not None:
            SLURM_CONF.write_bytes(backup)
        elif SLURM_CONF.exists() and MARKER in SLURM_CONF.read_text():
            SLURM_CONF.unlink()
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
        shutil.rmtree(d, ignore_errors=True)


def _logs(d: Path) -> str:
    out = []
    for f in sorted(d.glob("log/*.log")) + [d / "munge" / "munged.log"]:
        if f.exists():
            out.append(f"--- {f.name}\n" + "\n".join(f.read_text().splitlines()[-15:]))
    return "\n".join(out)


def _copy_workflow(dst: Path) -> Path:
    dst.mkdir(parents=True)
    shutil.copy2(ROOT / "Snakefile", dst)
    for sub in ("config", "workflow", "profiles"):
        shutil.copytree(ROOT / sub, dst / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _snakemake(workdir: Path, *args, timeout=600):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "SBATCH_", "SRUN_"))}
    t0 = time.time()
    r = _run([sys.executable, "-m", "snakemake", *TARGETS, *args], cwd=workdir, env=env, timeout=timeout)
    return r, time.time() - t0


def _jobcomp(d: Path):
    """Finished jobs from jobcomp/filetxt: {job id: {field: value}}."""
    out = {}
    for line in (d / "jobcomp.txt").read_text().splitlines():
        rec = dict(re.findall(r"(\w+)=(\S*)", line))
        out[rec["JobId"]] = rec
    return out


def _submissions(stdout: str):
    """rule, mem_mb, runtime, SLURM job id and job log of every submitted job, from Snakemake's log."""
    jobs, subs, cur = {}, [], None
    for line in stdout.splitlines():
        if m := re.match(r"\s*(?:local)?rule (\w+):", line):
            cur = {"rule": m.group(1)}
        elif cur is not None and (m := re.match(r"\s*jobid: (\d+)", line)):
            jobs[m.group(1)] = cur
        elif cur is not None and (m := re.match(r"\s*resources: (.*)", line)):
            cur.update((k, v) for k, v in re.findall(r"(\w+)=([^,]+)", m.group(1)))
        elif m := re.search(r"Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (\S+)\)", line):
            job = jobs[m.group(1)]
            subs.append(
                {
                    "rule": job["rule"],
                    "mem_mb": int(job["mem_mb"]),
                    "runtime": int(job["runtime"]),
                    "jobid": m.group(2),
                    "log": m.group(3),
                }
            )
    return subs


def _compare_nc(a: Path, b: Path):
    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        assert set(x.variables) == set(y.variables), a
        for v in x.variables:
            xa, ya = x[v].values, y[v].values
            if xa.dtype.kind == "f":
                assert np.array_equal(xa, ya, equal_nan=True), f"{a.name}: {v} differs"
            else:
                assert np.array_equal(xa, ya), f"{a.name}: {v} differs"
            assert x[v].attrs == y[v].attrs, f"{a.name}: attributes of {v} differ"
        kx, ky = (set(attrs) - set(RUN_SPECIFIC) for attrs in (x.attrs, y.attrs))
        assert kx == ky, f"{a.name}: global attributes differ"
        for k in kx:  # some attributes are arrays (a packing's unload_iterations)
            assert np.array_equal(np.asarray(x.attrs[k]), np.asarray(y.attrs[k])), f"{a.name}: attribute {k} differs"
        assert json.loads(x.attrs["inputs_sha256"]).keys() == json.loads(y.attrs["inputs_sha256"]).keys()
        assert x.attrs["host"] and y.attrs["host"]
        return dict(x.attrs), dict(y.attrs)


def test_smoke2d_through_slurm_matches_local_run(slurm_cluster, tmp_path):
    local = _copy_workflow(tmp_path / "local")
    cluster = _copy_workflow(tmp_path / "cluster")
    r_local, t_local = _snakemake(local, "--profile", "profiles/local", "--cores", "2")
    assert r_local.returncode == 0, r_local.stderr[-4000:]
    # the repository's profile, plus what this cluster lacks: an accounting database (poll
    # squeue instead of sacct) and accounts; short first poll so the test stays quick
    r, t_slurm = _snakemake(
        cluster,
        "--profile",
        "profiles/slurm",
        "--slurm-status-command",
        "squeue",
        "--slurm-no-account",
        "--slurm-init-seconds-before-status-checks",
        "2",
        "--latency-wait",
        "10",
    )
    log = r.stdout + r.stderr
    assert r.returncode == 0, log[-6000:] + "\n" + _logs(slurm_cluster)
    print(f"\nlocal run {t_local:.1f} s, SLURM run {t_slurm:.1f} s ({N_JOBS} jobs)")

    # every job went through sbatch, finished COMPLETED in SLURM's job-completion record and
    # got the rule's resources (sbatch --mem / --time / --cpus-per-task)
    subs = _submissions(log)
    assert len(subs) == N_JOBS, log[-4000:]
    assert sorted(s["rule"] for s in subs) == sorted(["packing"] + ["compaction"] * 3 + ["measurements", "histograms"])
    done = _jobcomp(slurm_cluster)
    for s in subs:
        rec = done.get(s["jobid"])
        assert rec is not None, f"SLURM job {s['jobid']} ({s['rule']}) not in the job-completion log"
        assert rec["JobState"] == "COMPLETED", rec
        assert rec["TimeLimit"] == str(s["runtime"]), (s, rec)
        assert re.search(rf"\bcpu=1,mem={s['mem_mb']}M\b", rec["Tres"]), (s, rec)
        assert Path(s["log"]).exists(), s  # the plugin's job log (.snakemake/slurm_logs/...)
    comp = [s for s in subs if s["rule"] == "compaction"]
    assert {s["mem_mb"] for s in comp} == {521}  # dem_mem_mb: 2 * (260 + 300 grains * 1e-3), rounded up

    # numba's pool followed the rule's threads inside the SLURM jobs
    for f in (cluster / "logs" / "compaction").glob("smoke2d_*.log"):
        assert "numba threads: 1 (rule threads 1, pool 1)" in f.read_text(), f

    # identical results; provenance the same as a local run's, plus the SLURM job id
    jobids = {s["jobid"] for s in subs}
    ncs = sorted(p.relative_to(local) for p in (local / "results").rglob("*.nc"))
    assert len(ncs) == 5  # packing, 3 compactions, histograms
    seen = set()
    for rel in ncs:
        attrs_local, attrs_slurm = _compare_nc(local / rel, cluster / rel)
        assert attrs_slurm.get("slurm_job_id") in jobids, (rel, attrs_slurm.get("slurm_job_id"))
        seen.add(attrs_slurm["slurm_job_id"])
        if "SLURM_JOB_ID" not in os.environ:
            assert "slurm_job_id" not in attrs_local
    assert len(seen) == len(ncs)  # each file from its own job
    a = pd.read_csv(local / TARGETS[0])
    b = pd.read_csv(cluster / TARGETS[0])
    cols = [c for c in a.columns if c not in RUN_SPECIFIC_COLUMNS]
    assert list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)
    sa = json.loads((local / (TARGETS[0] + ".json")).read_text())
    sb = json.loads((cluster / (TARGETS[0] + ".json")).read_text())
    assert sa.keys() | {"slurm_job_id"} == sb.keys() and sb["slurm_job_id"] in jobids
    assert sa["config_json"] == sb["config_json"] and sa["git_commit"] == sb["git_commit"]
