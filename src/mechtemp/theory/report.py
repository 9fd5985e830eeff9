r"""Reporting on the maximum-entropy solution of :mod:`mechtemp.theory.maxent` (Sec. II, Tables I-II).

The solver itself (Eqs. 5, 8, 11) lives in :mod:`mechtemp.theory.maxent`; this module only turns its
solutions into the workflow's outputs:

- :func:`table_frame`, :func:`compare_with_print`, :func:`table_dataset`: Tables I (2D) and
  II (3D) with the printed values beside ours (CSV / netCDF);
- :func:`disagreements`, :func:`explain_disagreement`, :func:`disagreements_markdown`: every
  printed entry that differs from ours beyond the print's precision, with a computed
  explanation;
- :func:`convergence_study`, :func:`plot_convergence`: the 3D solver's error against
  :func:`mechtemp.theory.maxent.reference_solution` vs run time and ``n_quad``;
- :func:`plot_distributions`: Figs. 1 and 2.
"""

from __future__ import annotations

import math

import numpy as np

from mechtemp.theory.maxent import (
    N_QUAD_3D,
    SQRT_PI,
    _h,
    _log_erfc,
    _moments_3d,
    _solve_3d,
    exponential_limit,
    pdf,
    reference_solution,
    solve,
    solve_table,
)


# --------------------------------------------------------------------------- Tables I and II
def table_frame(kappas, dim: int, n_quad: int | None = None):
    """Table I (dim=2) or II (dim=3) as a pandas DataFrame, one row per kappa.

    Columns: kappa, f0|lambda, A, S, U, log_A, variance, residual_norm, residual_mean,
    rel_error, A_out_of_range, n_quad.

    Parameters
    ----------
    kappas : iterable of float
        Inverse mechanical temperatures, each > 0.
    dim : int
        Dimension, 2 (Table I) or 3 (Table II).
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature (default :data:`~mechtemp.theory.maxent.N_QUAD_3D`).

    Returns
    -------
    pandas.DataFrame
        One row per kappa; every quantity dimensionless (x = f/fbar); ``n_quad`` 0 in 2D.
    """
    import pandas as pd

    rows = []
    for sol in solve_table(kappas, dim, n_quad):
        rows.append(
            {
                "kappa": sol.kappa,
                sol.shift_name: sol.shift,
                "A": sol.A,
                "S": sol.S,
                "U": sol.U,
                "log_A": sol.log_A,
                "variance": sol.variance,
                "residual_norm": sol.residual_norm,
                "residual_mean": sol.residual_mean,
                "rel_error": sol.rel_error,
                "A_out_of_range": sol.A_out_of_range,
                "n_quad": sol.n_quad if sol.n_quad is not None else 0,
            }
        )
    return pd.DataFrame(rows)


def _shift_name(dim):
    return "f0" if dim == 2 else "lambda"


def _printed_columns(dim):
    return [_shift_name(dim), "A", "S", "U"]


def compare_with_print(frame, printed_rows, dim: int):
    """Add paper_<q> and rel_diff_<q> = (paper - ours) / |ours| for q in (f0|lambda, A, S, U).

    ``printed_rows``: the printed table as rows [kappa, shift, A, S, U] (numbers or strings);
    kappas of ``frame`` absent from the print get NaN.

    Parameters
    ----------
    frame : pandas.DataFrame
        A :func:`table_frame` frame (not modified).
    printed_rows : sequence of sequence
        The printed table, rows [kappa, shift, A, S, U].
    dim : int
        Dimension, 2 (shift f0) or 3 (shift lambda).

    Returns
    -------
    pandas.DataFrame
        A copy of ``frame`` with the ``paper_<q>`` and ``rel_diff_<q>`` columns added.
    """
    out = frame.copy()
    printed = {float(r[0]): [float(v) for v in r[1:5]] for r in printed_rows}
    for j, q in enumerate(_printed_columns(dim)):
        paper = []
        for k in out["kappa"]:
            match = [v for pk, v in printed.items() if math.isclose(pk, k, rel_tol=1e-12)]
            paper.append(match[0][j] if match else math.nan)
        out[f"paper_{q}"] = paper
    for q in _printed_columns(dim):
        out[f"rel_diff_{q}"] = (out[f"paper_{q}"] - out[q]) / out[q].abs()
    return out


def _moments_at_shift(kappa: float, dim: int, shift: float, n_quad: int | None = None) -> dict:
    """Normalised P of Eq. (8)/(11) at a GIVEN shift (not solved): log_A, <x>, Var x, S, U."""
    if dim == 2:
        s = math.sqrt(kappa)
        t0 = -s * shift
        h = _h(t0)
        g = h + t0
        log_A = math.log(2.0 * s / SQRT_PI) - _log_erfc(t0)
        mean, var = h / s, (0.5 - g * h) / kappa
        return {"log_A": log_A, "mean": mean, "var": var, "S": -log_A + 0.5 + t0 * g, "U": var + mean * mean}
    log_z, m1, m2, m53 = _moments_3d(kappa, shift, n_quad or N_QUAD_3D)
    return {"log_A": -log_z, "mean": m1, "var": m2 - m1 * m1, "S": log_z + kappa * (m53 - shift * m1), "U": m53}


def _ulp(printed: str) -> float:
    """One unit in the last printed digit of a decimal string."""
    from decimal import Decimal

    return float(Decimal(1).scaleb(Decimal(printed.strip()).as_tuple().exponent))


def _round_like(value: float, printed: str) -> str:
    """``value`` written with as many decimals (of the mantissa, if 'e') as ``printed``."""
    mant, _, exp = printed.strip().lower().partition("e")
    decimals = len(mant.partition(".")[2])
    if exp:
        m, _, e = f"{float(value):.{decimals}e}".partition("e")
        return f"{m}e{int(e)}"
    return f"{float(value):.{decimals}f}"


def _one_digit_edits(printed: str):
    """Strings differing from ``printed`` by one digit substitution or one adjacent transposition
    (the typical OCR / typesetting slips), excluding the last digit (that is 'last-digit')."""
    s = printed.strip()
    mant, sep, exp = s.partition("e") if "e" in s else (s, "", "")
    pos = [i for i, c in enumerate(mant) if c.isdigit()]
    for i in pos[:-1]:
        for c in "0123456789":
            if c != mant[i]:
                yield mant[:i] + c + mant[i + 1 :] + sep + exp, f"digit '{mant[i]}'->'{c}'"
    for i, j in zip(pos[:-1], pos[1:]):
        if mant[i] != mant[j]:
            t = list(mant)
            t[i], t[j] = t[j], t[i]
            yield "".join(t) + sep + exp, f"transposed '{mant[i]}{mant[j]}'"


def explain_disagreement(
    kappa: float, dim: int, quantity: str, printed: str, printed_row: dict[str, str], ours: float
) -> tuple[str, str]:
    """(category, explanation) for a printed entry that disagrees with ``ours`` beyond half a
    unit in its last digit.  Every statement is computed:

    1. bounds: S <= 1 and U <= U(kappa -> 0) for every kappa (dS/dkappa, dU/dkappa <= 0);
    2. 'last digit': off by at most 1.5 units in the last printed digit;
    3. 'OCR digit error': one digit substitution / adjacent transposition makes it agree;
    4. self-consistency with the printed shift: the printed f0|lambda is put into Eq. (4) with
       our exact integrals; an A/S/U entry that follows from the printed shift (within the
       shift's rounding) inherits the shift's error, a shift that violates the mean constraint
       beyond its rounding is a 2003 root-solve error, and S/U entries whose printed constants
       do satisfy Eq. (4) are a 2003 quadrature error of the S/U integral.

    Parameters
    ----------
    kappa : float
        The row's kappa.
    dim : int
        Dimension, 2 or 3.
    quantity : {"f0", "lambda", "A", "S", "U"}
        The disagreeing column (the shift is f0 in 2D, lambda in 3D).
    printed : str
        The printed entry, as printed (its digits set the precision).
    printed_row : dict of str to str
        The whole printed row, column name -> printed string.
    ours : float
        Our value of ``quantity``.

    Returns
    -------
    category : str
        "last digit", "OCR/typesetting digit error", "inherited from the printed shift",
        "2003 root-solve error", "2003 normalisation error" or "2003 quadrature error".
    explanation : str
        The computed reason, with numbers.
    """
    ulp = _ulp(printed)
    p = float(printed)
    n_ulp = (p - ours) / ulp
    notes = []
    lim = exponential_limit(dim)
    if quantity in ("S", "U") and p > lim[quantity] and ours <= lim[quantity]:
        notes.append(f"printed {quantity} exceeds its kappa->0 bound {lim[quantity]:.6g}, which no kappa > 0 can reach")
    if abs(n_ulp) <= 1.5:
        trunc = _round_like(math.trunc(ours / ulp) * ulp, printed)
        how = " (ours truncated, not rounded, gives the print)" if float(trunc) == p else ""
        return "last digit", (
            f"off by {n_ulp:+.2f} units in the last printed digit; ours rounds to "
            f"{_round_like(ours, printed)}{how}: 2003 precision ~1 unit there"
            + ("; " + "; ".join(notes) if notes else "")
        )
    for cand, what in _one_digit_edits(printed):
        if abs(float(cand) - ours) <= 0.5 * ulp:
            return "OCR/typesetting digit error", (
                f"{what} in the print gives {cand}, which agrees with ours "
                f"({_round_like(ours, printed)})" + ("; " + "; ".join(notes) if notes else "")
            )
    shift_name = _shift_name(dim)
    shift_str = printed_row[shift_name]
    shift_p, shift_ulp = float(shift_str), _ulp(shift_str)
    at_print = _moments_at_shift(kappa, dim, shift_p)
    # sensitivity of everything to the shift, for its rounding allowance
    h = 1e-6 * max(1.0, abs(shift_p))
    up, dn = _moments_at_shift(kappa, dim, shift_p + h), _moments_at_shift(kappa, dim, shift_p - h)

    def allowance(key):
        return abs(up[key] - dn[key]) / (2 * h) * 0.5 * shift_ulp

    if quantity == shift_name:
        r = at_print["mean"] - 1.0
        ratio = abs(r) / max(allowance("mean"), 1e-300)
        return "2003 root-solve error", (
            f"with the printed {shift_name} the mean constraint gives int x P dx - 1 = {r:.2e}, "
            f"{ratio:.0f}x what rounding the printed value allows; absolute error "
            f"{p - ours:+.2e}" + ("; " + "; ".join(notes) if notes else "")
        )
    if quantity == "A":
        a_impl = math.exp(at_print["log_A"])
        tol = 0.5 * ulp + a_impl * allowance("log_A")
        if abs(p - a_impl) <= tol:
            return "inherited from the printed shift", (
                f"the A that normalises P at the printed {shift_name} is {a_impl:.7g}, matching the "
                f"print: the error comes from the printed {shift_name} ({shift_str})"
            )
        return "2003 normalisation error", (
            f"the printed (shift, A) violate int P dx = 1 by {p / a_impl - 1:+.2e} "
            f"(rounding of the printed {shift_name} allows {tol / a_impl:.1e})"
            + ("; " + "; ".join(notes) if notes else "")
        )
    impl = at_print[quantity]
    tol = 0.5 * ulp + allowance(quantity)
    if abs(p - impl) <= tol:
        return "inherited from the printed shift", (
            f"{quantity} evaluated at the printed {shift_name} is {impl:.7g}, matching the print: "
            f"the error comes from the printed {shift_name} ({shift_str})"
        )
    r_mean = at_print["mean"] - 1.0
    a_impl = math.exp(at_print["log_A"])
    r_norm = float(printed_row["A"]) / a_impl - 1.0
    tol_mean = allowance("mean")
    tol_norm = 0.5 * _ulp(printed_row["A"]) / a_impl + allowance("log_A")
    verdict = (
        "satisfy Eq. (4) within their printed precision"
        if abs(r_mean) <= tol_mean and abs(r_norm) <= tol_norm
        else "do not all satisfy Eq. (4) within their printed precision"
    )
    return "2003 quadrature error", (
        f"the printed constants {verdict} (int x P - 1 = {r_mean:.1e}, rounding allows "
        f"{tol_mean:.1e}; int P - 1 = {r_norm:.1e}, allows {tol_norm:.1e}) but {quantity} at the "
        f"printed {shift_name} is {impl:.7g}: the 2003 {quantity} integral is off by "
        f"{p - impl:+.2e} ({(p - impl) / ulp:+.0f} units in the last digit)"
        + ("; " + "; ".join(notes) if notes else "")
    )


def disagreements(printed_rows, dim: int, table: str = ""):
    """Every printed entry of Table I/II that differs from ours by more than half a unit in its
    last printed digit, with our value, relative difference and a computed explanation.

    ``printed_rows``: rows of STRINGS [kappa, shift, A, S, U] exactly as printed (the number of
    printed digits sets the precision).  Returns a pandas DataFrame.

    Parameters
    ----------
    printed_rows : sequence of sequence
        The printed table, rows [kappa, shift, A, S, U] (converted to str).
    dim : int
        Dimension, 2 (Table I) or 3 (Table II).
    table : str
        Label put in the ``table`` column (e.g. "I").

    Returns
    -------
    pandas.DataFrame
        One row per disagreeing entry: table, kappa, quantity, printed, ours, ours_rounded,
        rel_diff, last_digit_units, category, explanation.
    """
    import pandas as pd

    names = _printed_columns(dim)
    out = []
    for row in printed_rows:
        row = [str(v) for v in row]
        kappa = float(row[0])
        sol = solve(kappa, dim)
        ours = {names[0]: sol.shift, "A": sol.A, "S": sol.S, "U": sol.U}
        printed_row = dict(zip(names, row[1:5]))
        for q in names:
            pstr = printed_row[q]
            ulp = _ulp(pstr)
            n_ulp = (float(pstr) - ours[q]) / ulp
            if abs(n_ulp) <= 0.5:
                continue
            cat, why = explain_disagreement(kappa, dim, q, pstr, printed_row, ours[q])
            out.append(
                {
                    "table": table,
                    "kappa": kappa,
                    "quantity": q,
                    "printed": pstr,
                    "ours": ours[q],
                    "ours_rounded": _round_like(ours[q], pstr),
                    "rel_diff": (float(pstr) - ours[q]) / abs(ours[q]),
                    "last_digit_units": n_ulp,
                    "category": cat,
                    "explanation": why,
                }
            )
    return pd.DataFrame(
        out,
        columns=[
            "table",
            "kappa",
            "quantity",
            "printed",
            "ours",
            "ours_rounded",
            "rel_diff",
            "last_digit_units",
            "category",
            "explanation",
        ],
    )


# --------------------------------------------------------------------------- convergence
def convergence_study(kappas, n_values, dps: int = 32, repeats: int = 5):
    """3D solver error against :func:`reference_solution` and run time, per kappa and n_quad.

    Returns a pandas DataFrame with columns kappa, n_quad, time_s (best of ``repeats``
    uncached solves), err_lambda, err_log_A (absolute), err_S, err_U (relative), max_error,
    est_error (the solver's own estimate).

    Parameters
    ----------
    kappas : iterable of float
        Inverse mechanical temperatures, each > 0.
    n_values : iterable of int
        Gauss-Legendre node counts to try.
    dps : int
        Decimal digits of the mpmath reference.
    repeats : int
        Timed solves per (kappa, n_quad); the best counts.

    Returns
    -------
    pandas.DataFrame
        One row per (kappa, n_quad); ``time_s`` in seconds.
    """
    import time

    import pandas as pd

    rows = []
    for kappa in kappas:
        ref = reference_solution(kappa, 3, dps)
        for n in n_values:
            best = math.inf
            for _ in range(repeats):
                t = time.perf_counter()
                sol = _solve_3d(float(kappa), int(n))
                best = min(best, time.perf_counter() - t)
            err = {
                "err_lambda": float(abs((sol.shift - ref["shift"]) / ref["shift"])),
                "err_log_A": float(abs(sol.log_A - ref["log_A"])),
                "err_S": float(abs((sol.S - ref["S"]) / ref["S"])),
                "err_U": float(abs((sol.U - ref["U"]) / ref["U"])),
            }
            rows.append(
                {
                    "kappa": float(kappa),
                    "n_quad": int(n),
                    "time_s": best,
                    **err,
                    "max_error": max(err.values()),
                    "est_error": sol.rel_error,
                }
            )
    return pd.DataFrame(rows)


def table_dataset(frame, dim: int):
    """xarray Dataset (dimension ``kappa``) of a :func:`compare_with_print` frame, with units
    and long_name on every variable (all quantities are dimensionless, reduced x = f/fbar).

    Parameters
    ----------
    frame : pandas.DataFrame
        A :func:`compare_with_print` (or :func:`table_frame`) frame.
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    xarray.Dataset
        One variable per column of ``frame`` (booleans as int8), along ``kappa``.
    """
    import xarray as xr

    shift = _shift_name(dim)
    w = "x^2" if dim == 2 else "x^(5/3)"
    unit_u = "2 fbar^2/(3 pi E_*)" if dim == 2 else "(2 fbar^(5/3)/(5R)) (3R/(8E_*))^(2/3)"
    meta = {
        shift: f"{'f0 of Eq. (8)' if dim == 2 else 'lambda of Eq. (11)'}",
        "A": "normalisation constant A (inf/0 where exp(log_A) leaves float64)",
        "log_A": "natural log of A",
        "S": "entropy S = -int P ln P dx (k = 1)",
        "U": f"energy U = int {w} P dx, in units of {unit_u}",
        "variance": "variance of x = f/fbar",
        "residual_norm": "int P dx - 1 (solver's own integrals)",
        "residual_mean": "int x P dx - 1 (solver's own integrals)",
        "rel_error": "estimated relative error of shift, S, U (absolute for log_A)",
        "A_out_of_range": "1 where exp(log_A) is not a normal float64",
        "n_quad": "Gauss-Legendre nodes (3D); 0 = closed form (2D)",
    }
    ds = xr.Dataset(
        coords={
            "kappa": (
                "kappa",
                frame["kappa"].to_numpy(),
                {"units": "1", "long_name": "kappa, inverse mechanical temperature (Eq. 8 / Eq. 11)"},
            )
        }
    )
    for col in frame.columns:
        if col == "kappa":
            continue
        base = col.removeprefix("paper_").removeprefix("rel_diff_")
        values = frame[col].to_numpy()
        if values.dtype == bool:
            values = values.astype("int8")
        if col.startswith("paper_"):
            long_name = f"printed value (Ngan 2003, Table {'I' if dim == 2 else 'II'}) of {base}"
        elif col.startswith("rel_diff_"):
            long_name = f"(printed - ours) / |ours| for {base}"
        else:
            long_name = meta.get(col, col)
        ds[col] = ("kappa", values, {"units": "1", "long_name": long_name})
    return ds


def disagreements_markdown(frame) -> str:
    """Markdown report of a :func:`disagreements` frame (both tables).

    Parameters
    ----------
    frame : pandas.DataFrame
        Rows of :func:`disagreements`, of one or both tables.

    Returns
    -------
    str
        The report: counts per table and category, then one table row per entry.
    """
    lines = [
        "# Printed Tables I and II vs this computation",
        "",
        "Every printed entry of Ngan (2003) that differs from our value by more than half a unit",
        "in its last printed digit. rel_diff = (printed - ours)/|ours|; 'units' = difference in",
        "units of the last printed digit. Our values are accurate to < 1e-12 relative",
        "(see results/convergence/ and tests/test_maxent.py); explanations are computed by",
        "`mechtemp.theory.report.explain_disagreement`.",
        "",
    ]
    counts = frame.groupby(["table", "category"]).size()
    for (table, cat), n in counts.items():
        lines.append(f"- Table {table}: {n} x {cat}")
    lines += [
        "",
        "| table | kappa | quantity | printed | ours | rel_diff | units | category | explanation |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in frame.itertuples():
        lines.append(
            f"| {r.table} | {r.kappa:g} | {r.quantity} | {r.printed} | {r.ours:.10g} | "
            f"{r.rel_diff:+.2e} | {r.last_digit_units:+.1f} | {r.category} | {r.explanation} |"
        )
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures
def plot_distributions(kappas, dim: int, x_max: float = 10.0, n_quad: int | None = None):
    """Fig. 1 (dim=2) / Fig. 2 (dim=3): P(x) for each kappa on a log axis, with e^{-x}; one
    journal column wide, the fonts of Figs. 3-9 (:mod:`mechtemp.core.style`).

    Parameters
    ----------
    kappas : sequence of float
        Inverse mechanical temperatures, one curve each.
    dim : int
        Dimension, 2 (Eq. 8) or 3 (Eq. 11).
    x_max : float
        Right end of the x = f/fbar axis.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    from mechtemp.core.style import COLUMN_IN, RC, caption

    x = np.linspace(0.0, x_max, 1001)
    with plt.rc_context(RC):
        fig = plt.figure(figsize=(COLUMN_IN, 2.9))
        ax = fig.add_axes([0.5 / COLUMN_IN, 0.4 / 2.9, (COLUMN_IN - 0.58) / COLUMN_IN, 2.28 / 2.9])
        ax.semilogy(x, np.exp(-x), "k--", lw=1.0, label=r"$\kappa\to0$: $e^{-x}$")
        for kappa in kappas:
            ax.semilogy(x, pdf(x, kappa, dim, n_quad), lw=1.0, label=rf"$\kappa={kappa:g}$")
        ax.set_ylim(1e-5, 10.0)
        ax.set_xlim(0.0, x_max)
        ax.set_xlabel(r"normalised contact force $x = f/\bar f$")
        ax.set_ylabel(r"probability density $P(x)$")
        eq = r"$A\,e^{-\kappa(x-f_0)^2}$ (Eq. 8)" if dim == 2 else r"$A\,e^{-\kappa(x^{5/3}-\lambda x)}$ (Eq. 11)"
        ax.set_title(f"{dim}D equilibrium distribution {eq}")
        ax.legend(loc="upper right", ncol=2, columnspacing=1.0)
        caption(
            fig,
            f"Maximum-entropy distribution of the normalised contact force for {len(kappas)} values "
            f"of κ (theory, no simulation); mean of x = 1 for every κ.",
        )
    return fig


def plot_convergence(frame, default_n: int | None = None):
    """Error vs run time (left) and vs n_quad (right) of a :func:`convergence_study` frame.

    Parameters
    ----------
    frame : pandas.DataFrame
        A :func:`convergence_study` frame.
    default_n : int, optional
        The default node count, marked with a vertical line.

    Returns
    -------
    matplotlib.figure.Figure
        The two-panel figure.
    """
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.8))
    floor = np.finfo(float).tiny
    for kappa, g in frame.groupby("kappa"):
        err = np.maximum(g["max_error"].to_numpy(), 1e-17)
        ax1.loglog(g["time_s"] * 1e3, err, "o", ms=4, label=rf"$\kappa={kappa:g}$")
        ax2.semilogy(g["n_quad"], err, "o-", ms=3, label=rf"$\kappa={kappa:g}$")
        ax2.semilogy(g["n_quad"], np.maximum(g["est_error"], floor), ":", color=ax2.lines[-1].get_color())
    if default_n:
        ax2.axvline(default_n, color="k", lw=0.8, ls="--", label=f"default n = {default_n}")
    ax1.set_xlabel("run time per solve [ms]")
    ax2.set_xlabel("Gauss-Legendre nodes n_quad")
    for ax in (ax1, ax2):
        ax.set_ylabel("max error vs mpmath (rel.; abs. for ln A)")
        ax.axhline(1e-10, color="grey", lw=0.6)
    ax2.legend(fontsize=7)
    ax1.set_title("3D solver: error vs run time (flat: root-finding overhead)", fontsize=9)
    ax2.set_title("solid: true error, dotted: solver's estimate", fontsize=9)
    fig.tight_layout()
    return fig
