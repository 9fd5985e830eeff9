"""What the sensitivity budget can and cannot account for (mechtemp.analysis.budget)."""

import numpy as np
import pandas as pd
import pytest

from mechtemp.analysis.budget import budget_accounting, budget_markdown, cite_in_rows, combined_shift, level_verdicts


def budget(sign=1.0):
    """2D, two loads; at the low load: a, b, c levels of three factors and N (sign flips every shift)."""
    rows = []
    for load in (1e-3, 10.0):
        rows.append(dict(factor="drag", level="1e-3", is_base=True, delta=0.0, hw=0.0, load=load, est="mle"))
        rows += [
            dict(factor="drag", level="0", is_base=False, delta=-0.10, hw=0.05, load=load, est="mle"),
            dict(factor="drag", level="0.01", is_base=False, delta=-0.03, hw=0.05, load=load, est="mle"),
            dict(factor="weighting", level="log", is_base=False, delta=-0.03, hw=0.05, load=load, est="lsq"),
            dict(factor="law", level="linear2d", is_base=False, delta=+0.02, hw=0.03, load=load, est="mle"),
            dict(factor="n_grains", level="2000", is_base=False, delta=-0.20, hw=0.01, load=load, est="mle"),
            dict(factor="n_grains", level="inf", is_base=False, delta=-0.05, hw=0.02, load=load, est="mle"),
        ]
    b = pd.DataFrame(rows)
    return pd.DataFrame(
        {
            "dim": 2,
            "factor": b["factor"],
            "kind": "packing",
            "level": b["level"],
            "is_base": b["is_base"],
            "load": b["load"],
            "estimator": b["est"],
            "kappa": 0.26 + sign * b["delta"],
            "kappa_lo": 0.2,
            "kappa_hi": 0.3,
            "n_grains": 1000,
            "n_packings": 10,
            "delta_kappa": sign * b["delta"],
            "delta_kappa_lo": sign * b["delta"] - b["hw"],
            "delta_kappa_hi": sign * b["delta"] + b["hw"],
        }
    )


def verdicts_by_level(v):
    return {f"{r.factor}={r.level}": r.verdict for r in v.itertuples()}


def test_a_level_reaches_could_or_cannot_account_for_the_difference():
    v = verdicts_by_level(level_verdicts(budget(), dim=2, load=1e-3, needed=-0.07))
    assert v == {
        "n_grains=2000": "reaches",
        "drag=0": "reaches",
        "n_grains=inf": "could",
        "drag=0.01": "could",
        "weighting=log": "could",
        "law=linear2d": "cannot",
    }
    # a larger gap: drag=0's interval (-0.15) still reaches -0.12, its point estimate does not
    assert verdicts_by_level(level_verdicts(budget(), dim=2, load=1e-3, needed=-0.12))["drag=0"] == "could"
    assert verdicts_by_level(level_verdicts(budget(), dim=2, load=1e-3, needed=-0.16))["drag=0"] == "cannot"


def test_the_verdicts_are_symmetric_under_a_change_of_sign():
    down = level_verdicts(budget(), dim=2, load=1e-3, needed=-0.07)
    up = level_verdicts(budget(-1.0), dim=2, load=1e-3, needed=+0.07)
    assert verdicts_by_level(down) == verdicts_by_level(up)


def test_the_combination_adds_each_factors_most_favourable_level_without_n():
    v = level_verdicts(budget(), dim=2, load=1e-3, needed=-0.07)
    c = combined_shift(v, -0.07)
    assert sorted(c["levels"]) == ["drag=0", "weighting=log"]  # not drag=0.01, not law (wrong way), not N
    assert c["shift"] == pytest.approx(-0.13)
    assert c["half_width"] == pytest.approx(np.hypot(0.05, 0.05))
    assert c["reaches"] and c["within"]
    c = combined_shift(v, -0.2)
    assert not c["reaches"] and c["within"]  # -0.13 - 0.071 reaches -0.2
    assert not combined_shift(v, -0.3)["within"]
    up = combined_shift(level_verdicts(budget(), dim=2, load=1e-3, needed=+0.01), +0.01)
    assert up["levels"] == ["law=linear2d"] and up["reaches"]


def comparison_frame():
    return pd.DataFrame(
        {
            "dim": [2, 2, 2, 2],
            "quantity": [
                "kappa_2D, invariant range (MLE)",
                "kappa_2D, invariant range (LSQ)",
                "kappa_2D, highest load (MLE)",
                "Z, low load",
            ],
            "paper": [0.2, 0.2, 0.7, 4.0],
            "ours": [0.27, 0.275, 1.05, 3.94],
            "evidence": ["e"] * 4,
        }
    )


def test_the_accounting_sets_each_kappa_against_its_load_and_cites_it_in_the_rows():
    b = budget()
    b.loc[b["load"] == 10.0, ["delta_kappa", "delta_kappa_lo", "delta_kappa_hi"]] *= 5  # the high load moves more
    acc = budget_accounting(b, comparison_frame())
    assert [(a["quantity"], a["load"]) for a in acc] == [
        ("kappa_2D, invariant range (MLE)", 1e-3),
        ("kappa_2D, highest load (MLE)", 10.0),
    ]
    assert acc[0]["needed"] == pytest.approx(-0.07) and acc[1]["needed"] == pytest.approx(-0.35)
    assert acc[1]["combined"]["shift"] == pytest.approx(-0.65) and acc[1]["combined"]["reaches"]
    text = budget_markdown(acc)
    inv = text.split("**kappa_2D, invariant range (MLE)**")[1].split("**")[0]
    assert "Reaches: drag=0 -0.100 [-0.150, -0.050]" in inv and "n_grains" not in inv  # N: not a choice
    assert inv.rstrip().endswith("Size: kappa(N -> inf) - kappa(1000) = -0.050 [-0.070, -0.030].")
    assert (
        "weighting=log (LSQ)" in inv.split("Could:")[1]
        and "Cannot (no level of the factor reaches its interval): law" in inv
    )
    rows = cite_in_rows(comparison_frame(), acc)
    assert rows.loc[0, "evidence"].startswith("e. Sensitivity budget at 0.001: 1 level(s) reach")
    assert rows.loc[1, "evidence"] == "e" and rows.loc[3, "evidence"] == "e"  # LSQ and Z rows untouched


def test_the_boundary_is_quoted_apart_with_its_welch_interval():
    """The paper's containers are walled: a periodic cell is not one of its choices, so it never
    enters the combination, and the markdown quotes its unpaired shift apart."""
    b = budget()
    extra = b[b["factor"] == "drag"].head(2).copy()
    extra["factor"], extra["level"] = "boundary", ["walls", "periodic"]
    extra["is_base"] = [True, False]
    extra["delta_kappa"], extra["delta_kappa_lo"], extra["delta_kappa_hi"] = [0.0, -0.30], [0.0, -0.41], [0.0, -0.19]
    b = pd.concat([b, extra], ignore_index=True)
    v = level_verdicts(b, dim=2, load=1e-3, needed=-0.07)
    assert verdicts_by_level(v)["boundary=periodic"] == "reaches"
    c = combined_shift(v, -0.07)
    assert not any(lv.startswith("boundary") for lv in c["levels"])
    assert c == combined_shift(v[v["factor"] != "boundary"], -0.07)
    comparison = pd.DataFrame(
        {"quantity": ["kappa_2D, invariant range (MLE)"], "dim": [2], "paper": [0.2], "ours": [0.27], "evidence": ["x"]}
    )
    text = budget_markdown(budget_accounting(b, comparison))
    assert "Boundary (unpaired, Welch): kappa(periodic) - kappa(walls) = -0.300 [-0.410, -0.190]." in text
    assert "boundary=periodic" not in text.split("Boundary (unpaired")[0].split("Reaches:")[1]
