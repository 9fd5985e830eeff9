"""Tests of mechtemp.analysis.summary.build_summary and mechtemp.analysis.comparison on small fake inputs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mechtemp.analysis import comparison as C
from mechtemp.analysis.summary import SUMMARY_COLUMNS, build_summary

P2 = [1e-4, 1e-2, 1.0, 10.0]
P3 = [0.001, 0.1, 1.0, 10.0]


def fake_measurements(pressures, dim, unit_E, packings=("a", "b")):
    rows = []
    for ip, p in enumerate(pressures):
        for k, pk in enumerate(packings):
            z = (4.0 if dim == 2 else 6.0) + 0.3 * ip + 0.1 * k
            phi = 0.84 + 0.02 * ip
            pE = p * unit_E
            rows.append(
                {
                    "packing": pk,
                    "pressure": p,
                    "pressure_unit": "unit" if dim == 2 else "GPa",
                    "pressure_over_E": pE,
                    "converged": 1,
                    "iterations": 1000 + k,
                    "max_residual": 1e-9 * (k + 1),
                    "stress_error": 1e-10,
                    "stress_error_signed": -1e-10 * (k + 1),
                    "wall_time": 2.0,
                    "n_grains": 100 * (k + 1),
                    "n_rattlers": 5 * k,
                    "n_bulk": 50,
                    "Z": z,
                    "Z_raw": z - 0.1,
                    "Z_bulk": z + 0.2,
                    "n_grain_contacts": 200 * (k + 1),
                    "mean_force": math.pi * pE / (z * phi) * (1 + 0.01 * k),
                    "phi": phi,
                    "phi_bulk": phi + 0.01,
                    "deformation_max": 0.01 * ip,
                    "deformation_mean": 0.003 * ip,
                    "crystalline_fraction": 0.1 * ip,
                    "psi6_local": 0.7,
                    "psi6_global": 0.3,
                    "q6_mean": 0.45,
                }
            )
    return pd.DataFrame(rows)


def fake_fits(pressures, kappas, pooled_max, packings=("a", "b")):
    rows = []
    for p, k in zip(pressures, kappas):
        rows.append(
            {
                "label": f"{p:g}",
                "pressure": p,
                "pressure_max": p,
                "n_forces": 600,
                "mean_T": 1.5,
                "kappa_mle": k,
                "kappa_mle_lo": 0.8 * k,
                "kappa_mle_hi": 1.25 * k,
                "kappa_lsq": 1.1 * k,
                "kappa_lsq_lo": 0.85 * k,
                "kappa_lsq_hi": 1.4 * k,
                "lsq_chi2_per_dof": 1.1,
                "weighting": "poisson",
                "ci_level": 0.95,
                **{f"kappa_mle_{pk}": k for pk in packings},
            }
        )
    low = [k for p, k in zip(pressures, kappas) if p <= pooled_max]
    rows.append(
        {
            **rows[0],
            "label": "pooled",
            "pressure": np.nan,
            "pressure_max": pooled_max,
            "kappa_mle": np.mean(low),
            "kappa_mle_lo": 0.9 * np.mean(low),
            "kappa_mle_hi": 1.1 * np.mean(low),
            "kappa_lsq": np.mean(low),
            "kappa_lsq_lo": 0.9 * np.mean(low),
            "kappa_lsq_hi": 1.1 * np.mean(low),
        }
    )
    return pd.DataFrame(rows)


PAPER = {
    "2d": {
        "kappa_invariant": 0.2,
        "invariant_up_to_units": 1.0,
        "kappa_highest": 0.7,
        "Z_low": 4.0,
        "Z_1unit": 4.3,
        "Z_highest": 5.2,
        "zf_over_pi_d_p": 1.0,
        "mean_force_drop_highest": 0.3,
    },
    "3d": {
        "kappa_invariant": 0.7,
        "invariant_up_to_GPa": 1.0,
        "kappa_highest": 1.2,
        "Z_low": 6.0,
        "Z_1GPa": 7.5,
        "Z_highest": 9.8,
        "deformation_highest": 0.088,
    },
}


@pytest.fixture
def scenes():
    k2, k3 = [0.2, 0.21, 0.19, 0.7], [0.7, 0.72, 0.69, 1.2]
    m2, m3 = fake_measurements(P2, 2, 5e-3), fake_measurements(P3, 3, 1 / 200)
    f2, f3 = fake_fits(P2, k2, 1.0), fake_fits(P3, k3, 1.0)
    s2 = build_summary(m2, f2, dim=2, law="paper2d", material={"nu": 0.3})
    s3 = build_summary(m3, f3, dim=3, law="paper3d", material={"nu": 0.3})
    return s2, f2, s3, f3


def test_summary_pools_packings(scenes):
    s2, _, s3, _ = scenes
    assert list(s2.columns[: len(SUMMARY_COLUMNS)]) == SUMMARY_COLUMNS
    assert len(s2) == len(P2) and list(s2["pressure"]) == P2
    r = s2.iloc[0]
    # Z over non-rattlers: packing a 100 grains (Z 4.0), b 195 non-rattlers (Z 4.1)
    assert r["Z"] == pytest.approx((4.0 * 100 + 4.1 * 195) / 295)
    assert r["Z_with_rattlers"] == pytest.approx(2 * 600 / 300)
    assert r["n_contacts"] == 600 and r["n_packings"] == 2
    assert r["stress_error"] == pytest.approx(-2e-10) and r["max_residual"] == pytest.approx(2e-9)
    assert r["wall_time_s"] == pytest.approx(4.0)
    assert r["kappa_lo"] == pytest.approx(0.8 * 0.2) and r["kappa_hi"] == pytest.approx(1.25 * 0.2)
    assert r["theta_lo"] < r["theta"] < r["theta_hi"]
    # theta ~ fbar^2 / kappa
    q = s2.iloc[1]
    assert q["theta"] / r["theta"] == pytest.approx((q["mean_force"] / r["mean_force"]) ** 2 * 0.2 / 0.21)


def test_comparison_structure(scenes):
    s2, f2, s3, f3 = scenes
    dis = pd.DataFrame(
        {
            "table": ["I", "I", "II"],
            "kappa": [0.01, 6, 10],
            "quantity": ["U", "A", "S"],
            "printed": ["2.10601", "1.38253", "0.20110"],
            "ours": [1.9634, 1.38235, 0.20437],
            "rel_diff": [0.0726, 1.3e-4, -0.016],
            "category": ["x", "y", "z"],
            "explanation": ["e1", "e2", "e3"],
        }
    )
    meta = {"pooled_max": 1.0, "n_grains": "100/200", "n_packings": 2, "paper_n": "11112"}
    fr = C.build_comparison(s2, f2, s3, f3, PAPER, dis, scenes=("s2", "s3"), meta_2d=meta, meta_3d=meta, n_table_rows=1)
    assert list(fr.columns) == C.COLUMNS
    assert set(fr["dim"]) == {0, 2, 3}
    assert (fr["dim"] == 0).sum() == 2  # one per table
    assert fr.loc[fr["dim"] == 0, "quantity"].iloc[0].startswith("Table I, kappa = 0.01, U")
    ok = np.isfinite(fr["ours"])
    np.testing.assert_allclose(fr.loc[ok, "difference"], fr.loc[ok, "ours"] - fr.loc[ok, "paper"])
    q = fr.set_index(["dim", "quantity"])
    assert q.loc[(2, "P(f/fbar) invariant with load up to [unit]"), "ours"] == pytest.approx(1.0)
    assert q.loc[(2, "kappa_2D, invariant range (MLE)"), "ours"] == pytest.approx(np.mean([0.2, 0.21, 0.19]))
    assert q.loc[(2, "Z, low load"), "paper"] == 4.0
    # fake forces obey Z fbar phi = pi d p (up to 1 % packing b): the balance column is ~1
    assert q.loc[(2, "Z fbar / (pi d p)"), "ours"] > 1.1
    assert "Z_all fbar phi" in q.loc[(2, "Z fbar / (pi d p)"), "evidence"]
    assert q.loc[(3, "Z at 1 GPa"), "paper"] == 7.5 and q.loc[(3, "Z at 1 GPa"), "ours"] > 6
    assert all(len(e) > 20 for e in fr.loc[fr["dim"] > 0, "evidence"])
    md = C.comparison_markdown(fr, scenes=("s2", "s3"))
    for title in ("## 2D", "## 3D", "## Tables I-II"):
        assert title in md
    assert md.count("\n| ") >= len(fr) + 3  # data rows + one header per section


def test_invariance_limit_and_drop():
    f = fake_fits([0.01, 0.1, 1, 10], [0.2, 0.22, 0.21, 0.7], 1.0)
    assert C.invariance_limit(f) == 1
    f2 = fake_fits([0.01, 0.1, 1, 10], [0.2, 0.5, 0.21, 0.7], 1.0)
    assert C.invariance_limit(f2) == 0.01  # the first break ends the range
    p = np.array([1e-3, 1e-2, 1e-1, 1.0, 10.0])
    s = pd.DataFrame({"pressure": p, "p_over_E": 5e-3 * p, "mean_force": 2.0 * 5e-3 * p * np.r_[1, 1, 1, 1, 0.7]})
    assert C.mean_force_drop(s, 1.0) == pytest.approx(0.3)
    assert C.loglog_slope(p, p**2) == pytest.approx(2.0)


class _Named(dict):
    """A Snakemake-like named list: attributes, and iteration over the values."""

    __getattr__ = dict.__getitem__

    def __iter__(self):
        return iter(self.values())


def _run_comparison_script(tmp_path, scenes, budget_path):
    import runpy
    from pathlib import Path

    s2, f2, s3, f3 = scenes
    root = Path(__file__).resolve().parents[1]
    files = {
        "summary_2d": s2,
        "fits_2d": f2,
        "summary_3d": s3,
        "fits_3d": f3,
        "disagreements": pd.DataFrame(
            columns=["table", "kappa", "quantity", "printed", "ours", "rel_diff", "category", "explanation"]
        ),
    }
    inp = _Named()
    for k, df in files.items():
        df.to_csv(tmp_path / f"{k}.csv", index=False)
        inp[k] = str(tmp_path / f"{k}.csv")
    inp["paper"] = str(root / "config/paper/paper_values.yaml")
    meta = {"pooled_max": 1.0, "n_grains": "100/200", "n_packings": 2}
    budget = {"path": str(budget_path), "sha256": "x"} if budget_path else None
    sm = _Named(
        input=inp,
        output=_Named(csv=str(tmp_path / "c.csv"), md=str(tmp_path / "c.md")),
        log=[],
        threads=1,
        rule="comparison",
        params=_Named(scenes=["s2", "s3"], meta=[meta, meta], n_table_rows=1, budget=budget),
    )
    runpy.run_path(str(root / "workflow/scripts/analysis_comparison.py"), init_globals={"snakemake": sm})
    return (tmp_path / "c.md").read_text(), pd.read_csv(tmp_path / "c.csv")


def test_the_comparison_cites_the_budget_when_it_exists(tmp_path, scenes):
    from test_budget import budget

    b = budget()
    b.loc[:, "dim"] = 2
    b.to_csv(tmp_path / "kappa_budget.csv", index=False)
    s2, f2, s3, f3 = scenes
    f2 = f2.copy()
    f2.loc[f2["label"] == "pooled", ["kappa_mle", "kappa_mle_lo", "kappa_mle_hi"]] = [0.27, 0.26, 0.28]
    md, csv = _run_comparison_script(tmp_path, (s2, f2, s3, f3), tmp_path / "kappa_budget.csv")
    assert "## What could account for the kappa differences (sensitivity budget)" in md
    assert "**kappa_2D, invariant range (MLE)**: paper 0.2, ours 0.270, needed -0.070" in md
    row = csv[csv["quantity"] == "kappa_2D, invariant range (MLE)"].iloc[0]
    assert "Sensitivity budget at 0.001" in row["evidence"]
    side = (tmp_path / "c.md.json").read_text()
    assert "kappa_budget.csv" in side  # its hash is in the provenance
    md, _ = _run_comparison_script(tmp_path, (s2, f2, s3, f3), None)
    assert "The kappa sensitivity budget has not been built here" in md and "needed" not in md
