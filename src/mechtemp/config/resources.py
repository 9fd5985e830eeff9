"""Pass 3 of the config check: the jobs' memory and run-time estimates (the rules' resource
model) against this machine and the per-job limits, before any job starts.
"""

from __future__ import annotations

from mechtemp.config import MAX_JOB_MINUTES, ConfigError, all_scenes, top_cut_count


# ------------------------------------------------------------------ pass 3: resources
def machine_limits(global_resources: dict | None = None) -> dict:
    """Per-job limits: {resource: (limit, what sets it)}.  ``--resources mem_mb=... runtime=...``
    (command line or a profile's ``resources:``) wins; else this machine's memory and
    :data:`MAX_JOB_MINUTES`.

    Parameters
    ----------
    global_resources : dict, optional
        Snakemake's global resources (values or objects with a ``value``).

    Returns
    -------
    dict
        ``mem_mb`` (MB) and ``runtime`` (minutes), each (limit, what sets it).
    """
    import os

    given = {k: getattr(v, "value", v) for k, v in (global_resources or {}).items()}
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    limits = {
        "mem_mb": (int(mem), "this machine's memory"),
        "runtime": (MAX_JOB_MINUTES, "the 7-day cap on one job (--resources runtime=<minutes> sets another)"),
    }
    for k, how in (("mem_mb", "--resources mem_mb"), ("runtime", "--resources runtime")):
        if isinstance(given.get(k), (int, float)):
            limits[k] = (given[k], how)
    return limits


def resource_errors(config: dict, estimate, limits: dict) -> list[str]:
    """Jobs whose estimate exceeds a limit, each naming the key to change.

    ``estimate(job, scene, packing=None, pressure=None)`` -> {"mem_mb": ..., "runtime": ...}
    for job "packing", "compaction" or "scene" (the analysis of a whole scene), from the
    resource model of workflow/rules/common.smk; ``limits`` as :func:`machine_limits`.

    Parameters
    ----------
    config : dict
        The config with schema defaults (the sweeps' scenes are derived, :func:`all_scenes`).
    estimate : callable
        The resource model, as above.
    limits : dict
        From :func:`machine_limits`.

    Returns
    -------
    list of str
        One message per job (or group of alike jobs) over a limit.
    """
    origin = {
        f"{n}_{s}": (f"sweeps.{n}.sizes.{s}", f"sweeps.{n}") for n, sw in config["sweeps"].items() for s in sw["sizes"]
    }
    out = []

    def first_over(res, jobs):
        """The message of the first job in ``jobs`` over the ``res`` limit, or None."""
        limit, how = limits[res]
        unit = "MB" if res == "mem_mb" else "min"
        for key, what, change, job, kw in jobs:
            value = estimate(job, **kw)[res]
            if value > limit:
                return (
                    f"{key}: {what}: the {job} job needs ~{value:,} {unit} by the resource model "
                    f"(workflow/rules/common.smk), over {how}, {limit:,} {unit}, by {value / limit:.3g}x; "
                    f"{change}"
                )
        return None

    for name, sc in all_scenes(config).items():
        n_where, p_where = origin.get(name, (None, f"scenes.{name}"))
        for key, pk in sc["packings"].items():
            n_key = f"{n_where or f'scenes.{name}.packings.{key}'}.n_grains"
            what = f"{pk['n_grains']} grains"
            dep = {**config["deposition"], **sc.get("deposition", {})}
            periodic = sc.get("boundary", "walls") == "periodic"  # no fall, no top cut
            extra = (
                0 if periodic else top_cut_count(sc["dim"], pk["width"], sc["polydispersity"], dep.get("top_cut", 0.0))
            )
            deposited = f"{what} (+ {extra} deposited above them for deposition.top_cut)" if extra else what
            jobs = (
                []
                if "packings_from" in sc
                else [(n_key, deposited, "lower n_grains (or top_cut)", "packing", {"scene": name, "packing": key})]
            )
            jobs += [
                (
                    f"{n_key} / {p_where}.pressures.{i}",
                    f"{what} at pressure {p!r}",
                    "lower n_grains or raise the pressure",
                    "compaction",
                    {"scene": name, "packing": key, "pressure": p},
                )
                for i, p in enumerate(sc["pressures"])
            ]
            out += [m for m in (first_over("mem_mb", jobs), first_over("runtime", jobs)) if m]
            if n_where:
                break  # a sweep's packings of one size are alike: one message per size
        n_total = sum(p["n_grains"] for p in sc["packings"].values())
        msg = first_over(
            "mem_mb",
            [
                (
                    n_where or f"scenes.{name}",
                    f"{n_total} grains x {len(sc['pressures'])} pressures",
                    "fewer or smaller packings or pressures",
                    "scene",
                    {"scene": name},
                )
            ],
        )
        out += [msg] if msg else []
    return out


def check_resources(config: dict, estimate, limits: dict):
    """Raise :class:`ConfigError` for jobs that cannot fit (see :func:`resource_errors`).

    Parameters
    ----------
    config : dict
        The config with schema defaults (the sweeps' scenes are derived, :func:`all_scenes`).
    estimate : callable
        The resource model (:func:`resource_errors`).
    limits : dict
        From :func:`machine_limits`.

    Raises
    ------
    ConfigError
        If a job's estimate exceeds a limit.
    """
    errors = resource_errors(config, estimate, limits)
    if errors:
        raise ConfigError("these sizes do not fit (config/config.yaml with any overrides):\n  " + "\n  ".join(errors))
