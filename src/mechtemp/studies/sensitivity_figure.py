"""The figure of the kappa sensitivity budget (:mod:`mechtemp.studies.sensitivity`): a dot plot of
delta kappa per factor and level, one panel per dimension x load.  Apart from the study's
module so that editing the figure reruns only the pooling rule, never a factor job."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mechtemp.core.style import PAGE_IN, SMALL_PT, caption, styled
from mechtemp.studies.sensitivity_budget import paper_kappa


def plot_budget(table: pd.DataFrame, paper_sim: dict, caption_text: str = ""):
    """Dot plot of delta kappa per factor and level (with the packing-to-packing intervals), one
    panel per dimension x load; the dashed line is the paper's kappa minus the base protocol's.

    Parameters
    ----------
    table : pandas.DataFrame
        The budget (:func:`mechtemp.studies.sensitivity.budget_table`).
    paper_sim : dict
        The ``simulation:`` mapping of paper_values.yaml.
    caption_text : str
        Caption under the figure (none if empty).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    @styled
    def build():
        t = table[table["kind"] != "unavailable"]
        dims, loads = sorted(t["dim"].unique()), sorted(t["load"].dropna().unique())
        labels = {}  # per dimension: (factor, level) of every non-base row, in the table's order
        for _, r in t.drop_duplicates(["dim", "factor", "level"]).iterrows():
            lab = (r["factor"], str(r["level"]))
            if not r["is_base"] and lab not in labels.setdefault(r["dim"], []):
                labels[r["dim"]].append(lab)
        heights = [max(len(labels[d]), 1) for d in dims]
        fig, axes = plt.subplots(
            len(dims),
            len(loads),
            figsize=(PAGE_IN, 0.6 * len(dims) + 0.13 * sum(heights)),
            squeeze=False,
            sharey="row",
            gridspec_kw={"height_ratios": heights},
        )
        colour = {"packing": "C0", "compaction": "C2", "analysis": "C1"}
        for a, dim in enumerate(dims):
            ypos = {lab: i for i, lab in enumerate(labels[dim])}
            for b, load in enumerate(loads):
                ax = axes[a][b]
                g = t[(t["dim"] == dim) & (t["load"] == load) & ~t["is_base"].astype(bool)]
                for _, r in g.iterrows():
                    lo, hi = r["delta_kappa_lo"], r["delta_kappa_hi"]
                    err = (
                        None
                        if not (np.isfinite(lo) and np.isfinite(hi))
                        else [[r["delta_kappa"] - lo], [hi - r["delta_kappa"]]]
                    )
                    ax.errorbar(
                        r["delta_kappa"],
                        ypos[(r["factor"], str(r["level"]))],
                        xerr=err,
                        fmt="o",
                        ms=3,
                        color=colour.get(r["kind"], "k"),
                        elinewidth=0.8,
                        capsize=1.5,
                    )
                ax.axvline(0.0, color="0.5", lw=0.6)
                base = t[
                    (t["dim"] == dim) & (t["load"] == load) & t["is_base"].astype(bool) & (t["estimator"] == "mle")
                ]
                k_base = float(base["kappa"].mean()) if len(base) else math.nan
                k_paper = paper_kappa(paper_sim, int(dim), float(load))
                if np.isfinite(k_paper) and np.isfinite(k_base):
                    ax.axvline(
                        k_paper - k_base, color="C3", ls="--", lw=0.9, label=f"paper {k_paper:g} (base {k_base:.3g})"
                    )
                    ax.legend(loc="lower right", fontsize=SMALL_PT - 1, frameon=False)
                unit = "units" if dim == 2 else "GPa"
                ax.set_title(f"{int(dim)}D, p = {load:g} {unit}")
                ax.set_xlabel(r"$\Delta\kappa$ against the base level")
            axes[a][0].set_yticks(range(len(labels[dim])), [f"{f} = {lv}" for f, lv in labels[dim]])
            axes[a][0].set_ylim(len(labels[dim]) - 0.5, -0.5)  # first factor on top
        fig.tight_layout()
        if caption_text:
            caption(fig, caption_text)
        return fig

    return build()
