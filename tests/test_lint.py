"""Lint: ruff (check and format) on the Python, snakefmt on the Snakemake files (configuration in
pyproject.toml)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ["src", "tests", "workflow/scripts", "perf"]
SNAKEMAKE = ["Snakefile", "workflow/rules"]


def tool(name: str) -> str:
    exe = Path(sys.executable).parent / name
    found = str(exe) if exe.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is not installed: it is a test dependency (pip install -r environment.lock)")
    return found


def run(*args, cwd=ROOT):
    return subprocess.run(list(args), cwd=cwd, capture_output=True, text=True, timeout=300)


def test_ruff_finds_nothing():
    r = run(tool("ruff"), "check", "--no-cache", *PYTHON)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]


def test_python_is_formatted():
    r = run(tool("ruff"), "format", "--check", "--no-cache", *PYTHON)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:] + "\n(run: ruff format " + " ".join(PYTHON) + ")"


@pytest.mark.slow
def test_snakemake_files_are_formatted():
    r = run(tool("snakefmt"), "--check", *SNAKEMAKE)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:] + "\n(run: snakefmt Snakefile workflow/rules)"


def test_the_linters_catch_a_bad_file(tmp_path):
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")  # the project's rules
    (tmp_path / "bad.py").write_text("import os\n\n\ndef f(x):\n    y = 1\n    return x\n")
    r = run(tool("ruff"), "check", "--no-cache", "bad.py", cwd=tmp_path)
    assert r.returncode == 1 and "F401" in r.stdout and "F841" in r.stdout, r.stdout
    (tmp_path / "bad.smk").write_text('rule a:\n    output: "x"\n    shell:   "touch {output}"\n')
    r = run(tool("snakefmt"), "--check", "bad.smk", cwd=tmp_path)
    assert r.returncode != 0, r.stdout + r.stderr
    (tmp_path / "ugly.py").write_text("x = [1,2,\n  3]\n")
    r = run(tool("ruff"), "format", "--check", "--no-cache", "ugly.py", cwd=tmp_path)
    assert r.returncode == 1 and "ugly.py" in r.stdout + r.stderr, r.stdout + r.stderr
