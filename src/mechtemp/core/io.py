"""Atomic writers and checked readers.

Every long output is written to a temporary name in the same directory and renamed when
complete, so an interrupted run never leaves a half file that Snakemake would take as done.
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path beside ``path``; rename onto ``path`` only on success.

    Parameters
    ----------
    path : str or Path
        The final file; its directory is created if missing.
    suffix : str, optional
        Suffix of the temporary name (default: that of ``path``), for writers that pick the
        format from it.

    Yields
    ------
    Path
        The temporary file to write; removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates 0600; give the result the permissions an ordinary file would get
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_netcdf(ds, path, attrs: dict | None = None):
    """Write an xarray Dataset with the netCDF4 engine, atomically.

    ``attrs`` (e.g. :func:`mechtemp.core.provenance.provenance_attrs`) are merged into the
    global attributes.

    String variables (coordinates such as ``axis``, ``wall``, ``packing``) are written as
    netCDF character arrays (UTF-8), as the CF conventions have them; xarray reads them back as
    strings.  A variable named by another's ``bounds`` attribute gets no fill value (CF 7.1).

    Parameters
    ----------
    ds : xarray.Dataset
        The data to write (not modified).
    path : str or Path
        The netCDF file.
    attrs : dict, optional
        Global attributes added to those of ``ds``.
    """
    if attrs:
        ds = ds.copy()
        ds.attrs.update(attrs)
    encoding = {
        name: {"dtype": "S1"} for name, v in ds.variables.items() if v.dtype.kind in "OU" and "dtype" not in v.encoding
    }
    for v in ds.variables.values():  # CF: a bounds variable has no fill value
        if v.attrs.get("bounds") in ds.variables:
            encoding.setdefault(v.attrs["bounds"], {})["_FillValue"] = None
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)


def read_netcdf(path, required_vars=()):
    """Open a netCDF file fully into memory; a clear error naming the file if it is bad.

    Parameters
    ----------
    path : str or Path
        The netCDF file.
    required_vars : sequence of str
        Variables the file must hold.

    Returns
    -------
    xarray.Dataset
        The file's contents, loaded (the file is closed).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file cannot be read (corrupt or truncated) or lacks one of ``required_vars``.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"input netCDF file does not exist: {path}")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except Exception as exc:  # netCDF4 raises OSError/RuntimeError/ValueError variously
        raise ValueError(f"cannot read netCDF file {path} (corrupt or truncated?): {exc}") from exc
    missing = [v for v in required_vars if v not in ds.variables]
    if missing:
        raise ValueError(f"netCDF file {path} lacks required variables {missing}")
    return ds


def write_text(text: str, path):
    """Write a text file atomically.

    Parameters
    ----------
    text : str
        The file's contents.
    path : str or Path
        The file.
    """
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def write_csv(df, path, sidecar: dict | None = None, **kwargs):
    """Write a pandas DataFrame as CSV atomically; provenance to ``<path>.json`` if given.

    Parameters
    ----------
    df : pandas.DataFrame
        The table (written without its index).
    path : str or Path
        The CSV file.
    sidecar : dict, optional
        Provenance, written as JSON to ``<path>.json``.
    **kwargs
        Passed on to :meth:`pandas.DataFrame.to_csv`.
    """
    with atomic_path(path, suffix=".csv") as tmp:
        df.to_csv(tmp, index=False, **kwargs)
    if sidecar is not None:
        write_json(sidecar, str(path) + ".json")


def write_json(obj, path):
    """Write an object as indented JSON with sorted keys, atomically.

    Parameters
    ----------
    obj : object
        A JSON-serialisable object; anything else in it is written as its ``str``.
    path : str or Path
        The JSON file.
    """
    write_text(json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n", path)


def save_figure(fig, paths, provenance: dict | None = None):
    """Save a matplotlib figure to each path (pdf/png), atomically, with a JSON sidecar.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (saved at 300 dpi, tight bounding box).
    paths : str, Path or sequence of them
        Output files; each one's suffix picks its format.
    provenance : dict, optional
        Provenance, written as JSON to ``<path>.json`` beside each file.
    """
    for p in [paths] if isinstance(paths, (str, Path)) else paths:
        p = Path(p)
        with atomic_path(p) as tmp:
            fig.savefig(
                tmp,
                format=p.suffix.lstrip("."),
                dpi=300,
                bbox_inches="tight",
                metadata=None if p.suffix == ".png" else {"Creator": "mechtemp"},
            )
        if provenance is not None:
            write_json(provenance, str(p) + ".json")
