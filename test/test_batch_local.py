"""`tire-enveloping batch` on a LocalCluster of 2 workers, as a user runs it (the console
script as its own process), on a test-sized catalogue: two good tyres, one with a corrupt bag,
one without its start YAML, one whose runs cross no obstacle.

Pinned: each good tyre's fitted YAML equals `fit --workers 1` run alone (every value within
1e-9 relative, same seed and thread settings) and its verdicts those of `diagnose --workers 1`
run alone on that YAML; the three bad tyres fail with their reasons while the rest finish, the
exit status is non-zero and the last line counts the failures; a rerun recomputes nothing, a
rerun after deleting one tyre's outputs recomputes that one only, --force redoes a tyre.
"""

from __future__ import annotations

import json
import math
import shutil
from concurrent.futures import ThreadPoolExecutor

import pytest

from tire_enveloping.model import load_params

from batch_helpers import QUICK, cli, corrupt_a_bag, flat_road_copy, hidden_leftovers, record, small_fleet, summary

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]  # a loaded machine may take long
GOOD = ("tyre_000", "tyre_001")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    base = tmp_path_factory.mktemp("batch")
    cat = base / "cat"
    small_fleet(cat, 3)
    shutil.copytree(cat / "tyre_002", cat / "corrupt")
    corrupt = corrupt_a_bag(cat / "corrupt")
    shutil.copytree(cat / "tyre_002", cat / "nostart")
    (cat / "nostart" / "start.yaml").unlink()
    flat_road_copy(cat / "tyre_002", cat / "flat")
    shutil.rmtree(cat / "tyre_002")
    out = base / "out"
    r = cli("batch", cat, "--out", out, "--workers", "2", *QUICK)
    return {"cat": cat, "out": out, "run": r, "corrupt": corrupt}


def test_batch_runs_every_tyre_and_reports_one_row_each(batch):
    r, out = batch["run"], batch["out"]
    rows = summary(out)
    assert sorted(rows) == sorted(["corrupt", "flat", "nostart", *GOOD]), r.stdout + r.stderr
    for t in GOOD:
        assert rows[t]["status"] == "ok", rows[t]
        assert rows[t]["diagnosis"] and rows[t]["worker"].startswith("tcp://127.0.0.1:")
        for f in ("fitted.yaml", "fit.json", "diagnosis.json", "diagnosis.html", "extended.yaml", "batch.json"):
            assert (out / t / f).is_file(), f
        assert float(rows[t]["eps_softening_pct"]) < float(rows[t]["eps_start_pct"])
        assert rows[t]["cam.c_e"] != ""
    index = (out / "index.html").read_text()
    assert "tyre_000/diagnosis.html" in index and "<img" in index
    assert not hidden_leftovers(out)
    assert "\r" not in r.stderr  # no bar when stderr is not a terminal


def test_bad_tyres_fail_with_their_reasons_the_rest_finish_and_the_exit_is_non_zero(batch):
    r, out = batch["run"], batch["out"]
    rows = summary(out)
    assert r.returncode == 1, r.stdout + r.stderr
    assert rows["corrupt"]["status"].startswith("failed: bags: ")
    assert batch["corrupt"].name in rows["corrupt"]["status"]
    assert rows["nostart"]["status"].startswith("failed: inputs: no start YAML (start.yaml) in ")
    assert rows["flat"]["status"].startswith("failed: diagnose: no run crosses an obstacle")
    assert (out / "flat" / "fitted.yaml").is_file()  # what finished before the failure is kept
    last = r.stdout.strip().splitlines()[-1]
    assert "2 ok" in last and "3 failed" in last, last
    for t in ("corrupt", "nostart", "flat"):
        assert f"{t}" in r.stdout and "FAILED" in r.stdout


def _values(path):
    flat = load_params(path).to_flat()
    return flat


def test_each_tyre_equals_fit_and_diagnose_run_alone_with_one_worker(batch, tmp_path):
    cat, out = batch["cat"], batch["out"]

    def alone(t):
        bags = sorted((cat / t).glob("*.mcap"))
        fitted = tmp_path / f"{t}.yaml"
        f = cli(
            "fit",
            *bags,
            "--params",
            cat / t / "start.yaml",
            "--out",
            fitted,
            "--workers",
            "1",
            "--stages",
            "cam,softening",
            "--maxiter",
            "5",
        )
        assert f.returncode == 0, f.stderr
        d = cli(
            "diagnose",
            *bags,
            "--params",
            out / t / "fitted.yaml",
            "--json",
            tmp_path / f"{t}.json",
            "--workers",
            "1",
            "--quick",
        )
        assert d.returncode == 0, d.stderr
        return fitted, json.loads((tmp_path / f"{t}.json").read_text())

    with ThreadPoolExecutor(2) as ex:
        results = dict(zip(GOOD, ex.map(alone, GOOD)))
    for t, (fitted, diag) in results.items():
        a, b = _values(fitted), _values(out / t / "fitted.yaml")
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], float):
                assert math.isclose(a[k], b[k], rel_tol=1e-9, abs_tol=1e-300), (t, k, a[k], b[k])
            else:
                assert a[k] == b[k], (t, k)
        mine = json.loads((out / t / "diagnosis.json").read_text())
        assert mine["diagnosis"]["effects"] == diag["diagnosis"]["effects"]
        assert mine["diagnosis"].get("variants") == diag["diagnosis"].get("variants")
        assert [(e["name"], e["variant"], e["significant"]) for e in mine["effects"]] == [
            (e["name"], e["variant"], e["significant"]) for e in diag["effects"]
        ]
        for k in ("heldout_error_before_pct", "heldout_error_after_pct"):
            assert math.isclose(mine["diagnosis"][k], diag["diagnosis"][k], rel_tol=1e-9), k


def test_rerun_recomputes_nothing_and_after_deleting_one_tyre_only_that_one(batch):
    cat, out = batch["cat"], batch["out"]
    before = {t: record(out, t)["run"] for t in ("corrupt", "flat", "nostart", *GOOD)}
    r = cli("batch", cat, "--out", out, "--workers", "2", *QUICK)
    assert r.returncode == 1 and "5 up to date, 0 to run" in r.stdout, r.stdout + r.stderr
    assert {t: record(out, t)["run"] for t in before} == before
    shutil.rmtree(out / "tyre_001")
    r = cli("batch", cat, "--out", out, "--workers", "2", *QUICK)
    assert "4 up to date, 1 to run" in r.stdout, r.stdout + r.stderr
    after = {t: record(out, t)["run"] for t in before}
    assert after["tyre_001"] != before["tyre_001"]
    assert {t: v for t, v in after.items() if t != "tyre_001"} == {t: v for t, v in before.items() if t != "tyre_001"}
    assert summary(out)["tyre_001"]["status"] == "ok"


def test_force_redoes_a_tyre_whose_result_is_up_to_date(batch, tmp_path):
    cat, out = batch["cat"], batch["out"]
    manifest = tmp_path / "one.yaml"
    manifest.write_text(
        f"tyres:\n  - name: corrupt\n    start: {cat / 'corrupt' / 'start.yaml'}\n    bags: {cat / 'corrupt'}/*.mcap\n"
    )
    before = record(out, "corrupt")["run"]
    r = cli("batch", manifest, "--out", out, "--workers", "1", *QUICK)
    assert "1 up to date, 0 to run" in r.stdout, r.stdout + r.stderr
    r = cli("batch", manifest, "--out", out, "--workers", "1", "--force", *QUICK)
    assert "0 up to date, 1 to run" in r.stdout, r.stdout + r.stderr
    assert record(out, "corrupt")["run"] != before
    assert list(summary(out)) == ["corrupt"]
