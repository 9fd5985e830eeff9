"""mechtemp: reproduction of A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003).

Layers, bottom to top (a module imports only from its own layer and those below it;
tests/test_layers.py checks the import graph):

- ``core``       reduced units (``units``), atomic netCDF / CSV / figure writers and checked
                 readers (``io``), provenance of every output (``provenance``), logging and
                 threads (``runtime``), the figures' style (``style``)
- ``theory``     maximum-entropy force distributions, the solver (``maxent``: Sec. II, Eqs. 5,
                 8, 11); work of a Hertzian contact and theta (``work``: Eqs. 7, 10, 12-16);
                 Tables I-II, disagreements with the print, Figs. 1-2 (``report``)
- ``measure``    measurements on a static packing: volumes and packing fraction
                 (``geometry``), rattlers and Z (``network``), Love-Weber stress (``stress``),
                 psi6 / q6 (``order``), one table row (``packing``)
- ``dem``        the engine: contact laws (``contact``: Eqs. 6, 9, textbook Hertz), cell and
                 Verlet lists (``neighbours``), force assembly (``forces``), the FIRE 2.0
                 static solver with force-controlled walls (``minimize``: the driver; what it
                 minimises in ``problem``, the compiled step in ``fire_kernels``), velocity
                 Verlet (``integrate``), packings (``deposition``: Sec. III A), compactions with
                 checkpoints (``compaction``), closed-form starting states (``states``)
- ``analysis``   force histograms (``histogram``), kappa fits (``fit``: least squares, maximum
                 likelihood, bootstrap), summary table and theta (``summary``), Figs. 3-9
                 (``figures``), the paper's numbers beside ours (``comparison``), export for
                 OVITO / ParaView (``export``)
- ``config``     the config checked at the door, every bad key named (a module)
- ``studies``    stiff and extreme cases (``stability`` and its ``stability_*``), DEM error against run time
                 (``convergence``), the kappa sensitivity budget (``sensitivity``)
"""

__version__ = "0.1.0"

import hashlib as _hashlib
import os as _os
from pathlib import Path as _Path


def _drop_stale_numba_caches(root=None) -> bool:
    """Drop the package's numba caches when any of its sources changed since they were written.

    numba keys a cached kernel by its own file's time stamp only, so a kernel whose callee in
    another file changed (a contact law called by the FIRE loop) would be loaded stale.  The
    hash of every ``*.py`` of the package is kept in ``__pycache__/numba_sources.sha256``; when it
    differs, every ``__pycache__/*.nbi`` / ``*.nbc`` below ``root`` is deleted (numba recompiles:
    a file gone under a process loading it is a cache miss for numba, not an error) and the hash
    rewritten.  A read-only install keeps numba's own rule.  Returns whether caches were dropped.
    """
    root = _Path(__file__).resolve().parent if root is None else _Path(root)
    h = _hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    digest = h.hexdigest()
    stamp = root / "__pycache__" / "numba_sources.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for f in list(root.rglob("__pycache__/*.nbi")) + list(root.rglob("__pycache__/*.nbc")):
        try:
            f.unlink()
        except OSError:
            pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{_os.getpid()}.tmp")
        tmp.write_text(digest)
        _os.replace(tmp, stamp)
    except OSError:
        pass
    return True


_drop_stale_numba_caches()
REFERENCE = "A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003), doi:10.1103/PhysRevE.68.011301"

from mechtemp.core.runtime import pin_numba_pool as _pin_numba_pool  # noqa: E402

_pin_numba_pool()  # in a Snakemake script job: numba's pool = the rule's threads (before numba loads)
