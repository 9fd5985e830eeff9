"""The package drops its numba caches when a source changed: numba keys a cached kernel by its
own file only, so a kernel whose callee in another file changed would otherwise load stale."""

import shutil
from pathlib import Path

import mechtemp
from mechtemp.core.runtime import drop_stale_numba_caches

ROOT = Path(mechtemp.__file__).resolve().parent


def _fake_caches(pkg):
    made = [pkg / "dem" / "__pycache__" / "fire_kernels.run_chunk-1.py311.nbi", pkg / "__pycache__" / "x-2.py311.1.nbc"]
    for f in made:
        f.parent.mkdir(exist_ok=True)
        f.write_bytes(b"compiled")
    return made


def test_caches_are_kept_while_the_sources_stay_and_dropped_when_one_changes(tmp_path):
    pkg = tmp_path / "mechtemp"
    shutil.copytree(ROOT, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    made = _fake_caches(pkg)
    assert drop_stale_numba_caches(pkg)  # no record of the sources yet
    assert not any(f.exists() for f in made) and (pkg / "__pycache__" / "numba_sources.sha256").is_file()
    made = _fake_caches(pkg)
    assert not drop_stale_numba_caches(pkg) and all(f.exists() for f in made)
    with open(pkg / "dem" / "contact.py", "a") as fh:  # a callee of the cached kernel changes
        fh.write("\n# edited\n")
    assert drop_stale_numba_caches(pkg)
    assert not any(f.exists() for f in made)
    assert (pkg / "dem" / "contact.py").is_file()  # only caches are removed
