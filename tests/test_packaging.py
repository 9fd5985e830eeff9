"""The package says what it needs and what it is: every third-party import is a declared
dependency (the workflow's in the core list, so `pip install .` runs the default target), the
licence is the one pyproject.toml names, and a plain `pytest` leaves the machine alone (the
real-SLURM test runs only when asked, as .ci/run asks)."""

import ast
import os
import re
import subprocess
import sys
import tomllib
from importlib.metadata import packages_distributions

import pytest
from conftest import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _third_party_imports(files) -> set[str]:
    names = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("mechtemp", "__future__")}


def _distributions(modules, optional=frozenset()) -> set[str]:
    """The distributions of ``modules``; a module of ``optional`` (a test-only reader, each of
    its tests skipped without it) may be missing and stands for itself."""
    dists = packages_distributions()
    missing = [m for m in modules if m not in dists and m not in optional]
    assert not missing, f"imported but not installed: {missing}"
    return {d.lower().replace("_", "-") for m in modules for d in dists.get(m, [m])}


def test_every_imported_package_is_declared():
    core = {_name(r) for r in PYPROJECT["project"]["dependencies"]}
    test = {_name(r) for r in PYPROJECT["project"]["optional-dependencies"]["test"]}
    code = list((ROOT / "src/mechtemp").glob("*.py")) + list((ROOT / "workflow/scripts").glob("*.py"))
    assert _distributions(_third_party_imports(code)) <= core
    assert {"pandas", "jsonschema", "mpmath"} <= core  # jsonschema: imported by name in a function
    readers = {_name(r) for r in PYPROJECT["project"]["optional-dependencies"]["test-readers"]}
    tests = list((ROOT / "tests").glob("*.py"))
    imported = _third_party_imports(tests) - {f.stem for f in tests}  # (tests import conftest, each other)
    assert _distributions(imported, optional=readers) <= core | test | readers


def test_licence_file_is_the_declared_one():
    text = (ROOT / "LICENSE").read_text()
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}
    assert text.startswith("MIT License") and "Copyright (c) The mechtemp authors" in text


@pytest.mark.slow
def test_plain_pytest_skips_the_real_slurm_test_and_installs_nothing(tmp_path):
    """Outside CI the SLURM test is skipped before anything runs: an apt-get on PATH that would
    leave a mark is never called."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "apt-get").write_text(f"#!/bin/sh\ntouch {tmp_path / 'apt-get-was-called'}\nexit 1\n")
    (fake / "apt-get").chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "MECHTEMP_TEST_SLURM")}
    env["PATH"] = f"{fake}{os.pathsep}{env['PATH']}"
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", str(ROOT / "tests/test_slurm.py")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert "1 skipped" in r.stdout and "CI=true" in r.stdout, r.stdout[-2000:]
    assert not (tmp_path / "apt-get-was-called").exists()


def test_ci_runs_the_readme_test_command_with_ci_set():
    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quick start")[1].split("```bash\n")[1].split("```")[0].splitlines()
    ci = (ROOT / ".ci/run").read_text().splitlines()
    assert quick[1] in ci
    assert "export CI=true" in ci and ci.index("export CI=true") < ci.index(quick[1])
