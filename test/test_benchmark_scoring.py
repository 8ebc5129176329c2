"""Scoring of the blind benchmark (tire_enveloping.truth.score) and a small benchmark run.

The scorer is tested on hand-made reports that follow the contract's JSON keys against a
hand-made answer key; then one generated case goes through the benchmark command with the
real diagnosis (quick), and an oracle report is scored against the generated key.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import pytest

from tire_enveloping.truth.score import TARGETS, memory_kind, score, score_case, table


def _entry(effect: str, variant: str = "", e_rms: float = 20.0, meas_rms: float = 5000.0) -> dict:
    return {
        "effect": effect,
        "variant": variant,
        "strengths": {},
        "runs": {},
        "pooled": {"samples": 6000, "measured_rms_n": meas_rms, "effect_rms_n": 0.0 if effect == "none" else e_rms},
    }


def _report(effects: list[str], before: float = 1.0, after: float = 0.9, tried: list[dict] | None = None) -> dict:
    return {
        "scoring": "heldout",
        "folds": [],
        "baseline": {"error_pct": before, "segments": [], "runs": []},
        "effects": tried or [],
        "diagnosis": {
            "effects": effects,
            "ambiguous": [],
            "heldout_error_before_pct": before,
            "heldout_error_after_pct": after,
        },
    }


KEY = {
    "set": "tuning",
    "cases": {
        "case_001": _entry("softening", "rolling"),
        "case_002": _entry("hysteresis"),
        "case_003": _entry("damping"),
        "case_004": _entry("none"),
        "case_005": _entry("softening", "global"),
    },
}


def test_variance_share_is_the_share_of_the_effect_variance_removed():
    # B = 1.0 % of 5000 N = 50 N, A = 0.9 % = 45 N, E = 20 N: (2500 - 2025) / 400
    row = score_case(_entry("damping"), _report(["damping"], 1.0, 0.9))
    assert row["b_n"] == pytest.approx(50.0) and row["a_n"] == pytest.approx(45.0)
    assert row["variance_share"] == pytest.approx((50.0**2 - 45.0**2) / 20.0**2)
    assert row["shrink_pct"] == pytest.approx(10.0)
    assert row["right"]
    # removing exactly the effect's variance from B^2 = noise^2 + E^2 gives 1
    noise = 30.0
    b = math.sqrt(noise**2 + 20.0**2) / 5000.0 * 100.0
    a = noise / 5000.0 * 100.0
    assert score_case(_entry("damping"), _report(["damping"], b, a))["variance_share"] == pytest.approx(1.0)


def test_perfect_reports_meet_every_target():
    b = math.sqrt(30.0**2 + 20.0**2) / 50.0
    reports = {
        c: _report([] if e["effect"] == "none" else [e["effect"]], b, 30.0 / 50.0 if e["effect"] != "none" else b)
        for c, e in KEY["cases"].items()
    }
    res = score(KEY, reports)
    s = res["summary"]
    assert s["main_effect_right_share"] == 1.0 and s["none_right_share"] == 1.0
    only_effects = {"set": "x", "cases": {c: e for c, e in KEY["cases"].items() if e["effect"] != "none"}}
    s2 = score(only_effects, reports)["summary"]
    assert s2["targets"]["none_right_share"]["met"] is None and s2["all_targets_met"]
    assert s["median_variance_share"] == pytest.approx(1.0)
    assert s["all_targets_met"] and set(s["targets"]) == set(TARGETS)
    assert s["median_shrink_pct_none"] == pytest.approx(0.0)
    assert s["confusion"]["softening"] == {"softening": 2}


def test_wrong_missing_and_spurious_reports_are_counted():
    reports = {
        "case_001": _report(["hysteresis", "softening"]),  # wrong main effect
        "case_002": _report(["hysteresis"]),  # right
        "case_003": None,  # missing: wrong
        "case_004": _report(["damping"], 1.0, 0.99),  # effect-free reported with one
        "case_005": {"error": "DiagnoseError: boom"},
    }  # failed: wrong
    res = score(KEY, reports)
    s = res["summary"]
    assert s["main_effect_right_share"] == pytest.approx(0.25)
    assert s["none_right_share"] == 0.0
    assert s["n_missing_reports"] == 2
    assert not s["all_targets_met"]
    assert not s["targets"]["main_effect_right_share"]["met"]
    assert res["cases"]["case_005"]["error"] == "DiagnoseError: boom"
    assert s["confusion"]["none"] == {"damping": 1}
    assert s["confusion"]["damping"] == {"missing": 1}
    text = table(res)
    assert "NOT met" in text and "case_005" in text and "boom" in text


def test_softening_variant_is_read_from_the_candidates():
    tried = [
        {"name": "softening", "variant": "global", "heldout_error_pct": 0.80, "shrink_pct": 5.0, "params": {}},
        {"name": "softening", "variant": "rolling", "heldout_error_pct": 0.70, "shrink_pct": 9.0, "params": {}},
        {"name": "damping", "variant": "default", "heldout_error_pct": 0.60, "shrink_pct": 9.0, "params": {}},
    ]
    row = score_case(_entry("softening", "rolling"), _report(["softening"], tried=tried))
    assert row["variant_reported"] == "rolling" and row["right"]
    row = score_case(_entry("softening", "global"), _report(["softening"], tried=tried))
    assert row["variant_reported"] == "rolling"


def test_softening_variant_is_the_chosen_one_and_judged_by_its_memory_kind():
    tried = [
        {"name": "softening", "variant": "global", "heldout_error_pct": 0.70, "shrink_pct": 5.0, "params": {}},
        {"name": "softening", "variant": "strain_rolling", "heldout_error_pct": 0.75, "shrink_pct": 4.0, "params": {}},
    ]
    rep = _report(["softening"], tried=tried)
    rep["diagnosis"]["variants"] = {"softening": "strain_rolling"}
    key = {"set": "x", "cases": {"a": _entry("softening", "rolling"), "b": _entry("softening", "global")}}
    res = score(key, {"a": rep, "b": rep})
    assert res["cases"]["a"]["variant_reported"] == "strain_rolling"
    assert res["summary"]["softening_variant_right_share"] == 0.5  # right for a, wrong for b
    assert memory_kind("strain_global") == "global" and memory_kind("rolling") == "rolling"
    assert memory_kind("bogus") is None


def test_null_errors_do_not_crash_the_score():
    rep = _report(["damping"])
    rep["diagnosis"]["heldout_error_after_pct"] = None
    row = score_case(_entry("damping"), rep)
    assert row["variance_share"] is None and row["shrink_pct"] is None and row["right"]
    assert "damping" in table(score({"set": "x", "cases": {"c": _entry("damping")}}, {"c": rep}))


def test_diagnose_never_imports_the_truth():
    code = (
        "import sys, tire_enveloping.diagnose, tire_enveloping.cli.main; "
        "bad = [m for m in sys.modules if m.startswith('tire_enveloping.truth')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.slow
def test_small_benchmark_runs_end_to_end(tmp_path):
    """One generated case (short runs) through `benchmark` with the quick diagnosis; the
    outputs exist and follow the contract; an oracle report scores as right."""
    from tire_enveloping.cli import benchmark

    p = argparse.ArgumentParser()
    benchmark.add_arguments(p)
    out = tmp_path / "bench"
    args = p.parse_args(["--out", str(out), "--cases", "1", "--quick", "--span", "0.2", "--dx", "0.002", "--jobs", "1"])
    assert benchmark.run(args) == 0
    key = json.loads((out / "answer_key.json").read_text())
    assert set(key["cases"]) == {"case_001"}
    assert sorted(x.name for x in (out / "case_001").iterdir()) == [
        "run_01.mcap",
        "run_02.mcap",
        "run_03.mcap",
        "run_04.mcap",
        "run_05.mcap",
        "run_06.mcap",
        "start.yaml",
    ]
    report = json.loads((out / "reports" / "case_001.json").read_text())
    if "error" in report:
        pytest.fail(f"diagnosis failed: {report['error']}")
    for k in ("scoring", "folds", "baseline", "effects", "diagnosis"):
        assert k in report
    scored = json.loads((out / "score.json").read_text())
    assert set(scored["cases"]) == {"case_001"} and "summary" in scored
    assert (out / "score.txt").read_text().startswith("case")
    truth = key["cases"]["case_001"]["effect"]
    oracle = _report([] if truth == "none" else [truth])
    assert score(key, {"case_001": oracle})["cases"]["case_001"]["right"]
    with pytest.raises(FileExistsError):
        benchmark.run(args)
    # --cases-from: the same cases diagnosed and scored again without generating them
    again = tmp_path / "again"
    assert benchmark.run(p.parse_args(["--out", str(again), "--cases-from", str(out), "--quick"])) == 0
    assert not (again / "case_001").exists()  # no copy of the bags
    assert json.loads((again / "answer_key.json").read_text()) == key
    rep2 = json.loads((again / "reports" / "case_001.json").read_text())
    assert rep2["diagnosis"] == report["diagnosis"]  # a seeded diagnosis of the same bags
    assert json.loads((again / "score.json").read_text())["cases_from"] == str(out.resolve())
    from tire_enveloping.cli.main import CliError

    with pytest.raises(CliError, match="no answer_key.json"):
        benchmark.run(p.parse_args(["--out", str(tmp_path / "x"), "--cases-from", str(out / "case_001")]))
    with pytest.raises(CliError, match="holds 1 cases"):
        benchmark.run(p.parse_args(["--out", str(tmp_path / "y"), "--cases-from", str(out), "--cases", "3"]))
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_effect_fidelity_is_one_for_the_truth_zero_for_nothing_and_ignores_a_line_in_time():
    import numpy as np

    from tire_enveloping.truth.score import effect_fidelity

    k = np.arange(400, dtype=float)
    bump = 20.0 * np.exp(-(((k - 200.0) / 30.0) ** 2))
    entry = _entry("softening", "global")
    entry["runs"] = {
        "run_00": {"effect_contribution_n": (bump + 3.0 + 0.01 * k).tolist()},
        "run_01": {"effect_contribution_n": (0.5 * bump).tolist()},
    }
    lined = lambda v: (v - np.polyval(np.polyfit(k, v, 1), k)).tolist()  # noqa: E731
    perfect = {"effect_estimate_n": {"run_00": lined(bump), "run_01": lined(0.5 * bump)}}
    assert effect_fidelity(entry, perfect) == pytest.approx(1.0, abs=1e-9)
    nothing = {"effect_estimate_n": {"run_00": [0.0] * 400, "run_01": [0.0] * 400}}
    assert effect_fidelity(entry, nothing) == pytest.approx(0.0, abs=1e-12)
    # a term several times the effect (a softening absorbing the geometry) goes far below 0
    absorbing = {"effect_estimate_n": {"run_00": lined(-5.0 * bump), "run_01": lined(-2.5 * bump)}}
    assert effect_fidelity(entry, absorbing) < -10.0
    assert effect_fidelity(entry, {}) is None
    row = score_case(entry, {**_report(["softening"]), **perfect})
    assert row["fidelity"] == pytest.approx(1.0, abs=1e-9)


def test_second_effect_found_counts_only_two_effect_cases_with_both_reported():
    two = {**_entry("softening", "global"), "effects": ["softening", "damping"]}
    key = {"set": "tuning", "cases": {"a": two, "b": dict(two), "c": _entry("damping")}}
    reports = {"a": _report(["softening", "damping"]), "b": _report(["softening"]), "c": _report(["damping"])}
    res = score(key, reports)
    assert res["cases"]["a"]["second_found"] is True and res["cases"]["b"]["second_found"] is False
    assert res["cases"]["c"]["second_found"] is None
    assert res["summary"]["second_effect_found_share"] == pytest.approx(0.5)


def test_a_set_the_family_does_not_have_is_refused_by_name_and_writes_nothing(tmp_path):
    """`holdout2` is the tread family's second holdout set; the ring family has none."""
    import argparse

    from tire_enveloping.cli import benchmark

    p = argparse.ArgumentParser()
    benchmark.add_arguments(p)
    out = tmp_path / "b"
    args = p.parse_args(["--out", str(out), "--set", "holdout2", "--family", "ring", "--cases", "1", "--no-diagnose"])
    with pytest.raises(ValueError, match=r"unknown case set 'holdout2' of the ring family \(one of tuning, holdout\)"):
        benchmark.run(args)
    assert not out.exists() and list(tmp_path.iterdir()) == []
