"""`tire-enveloping batch` stopped by Ctrl-C, and a tyre over the worker memory limit.

Pinned: SIGINT to the batch's process group (what Ctrl-C in a terminal sends: the client and
its local workers) keeps every finished tyre whole, leaves no partial or temporary file and no
process, exits non-zero, and a rerun finishes only the rest; a tyre that exceeds --memory-limit
fails with a message naming the limit while the other tyres finish; a limit below what an idle
worker needs is refused before anything runs.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from batch_helpers import FIT_ONLY, cli, hidden_leftovers, popen, record, small_fleet, summary

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]  # a loaded machine may take long


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    cat = tmp_path_factory.mktemp("interrupt") / "cat"
    small_fleet(cat, 4, seed=21)
    return cat


def _own_group_with_sigint() -> None:
    """In the child: its own process group (a terminal's foreground job), and SIGINT at its
    default even when this test runs where it is ignored (a shell's background job)."""
    os.setsid()
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _gone(pgid: int, within: float = 30.0) -> bool:
    end = time.monotonic() + within
    while time.monotonic() < end:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


def test_ctrl_c_keeps_finished_tyres_leaves_no_partial_file_and_exits_non_zero(catalogue, tmp_path):
    out = tmp_path / "out"
    p = popen("batch", catalogue, "--out", out, "--workers", "2", *FIT_ONLY, preexec_fn=_own_group_with_sigint)
    lines = []
    sent = False
    for line in p.stdout:
        lines.append(line)
        if line.startswith("[1/4]") and not sent:
            os.killpg(p.pid, signal.SIGINT)
            sent = True
    rc = p.wait(timeout=600)
    text = "".join(lines) + p.stderr.read()
    assert sent, text
    assert rc == 130, text
    assert _gone(p.pid), "a process of the batch (a worker) outlived it"
    done = [d.name for d in out.iterdir() if d.is_dir() and not d.name.startswith(".")]
    assert done, text
    for t in done:  # every tyre folder there is complete
        rec = record(out, t)
        assert rec["status"] == "ok"
        assert all((out / t / f).is_file() for f in rec["files"])
    assert not hidden_leftovers(out)
    rows = summary(out)
    assert len(rows) == 4
    assert {t for t, r in rows.items() if r["status"] == "ok"} == set(done)
    assert all(r["status"] == "failed: engine: not run (interrupted)" for t, r in rows.items() if t not in done)
    assert "interrupted" in [ln for ln in lines if ln.strip()][-2]  # the batch's own stdout
    assert "Traceback" not in text  # the workers ignore the terminal's SIGINT: the batch stops them

    r = cli("batch", catalogue, "--out", out, "--workers", "2", "--dashboard", *FIT_ONLY)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{len(done)} up to date, {4 - len(done)} to run" in r.stdout
    assert "Dask dashboard at http://127.0.0.1:" in r.stdout
    assert all(row["status"] == "ok" for row in summary(out).values())


def _huge_tyre(cat: Path, like: Path, samples: int) -> None:
    """A tyre with one run of ``samples`` samples (the fast model: quick to make)."""
    from tire_enveloping.io import write_run
    from tire_enveloping.model import load_params, trapezoidal_cleat
    from tire_enveloping.synth import RunSpec, generate_run

    d = cat / "huge"
    d.mkdir()
    (d / "start.yaml").write_text((like / "start.yaml").read_text())
    p = load_params(d / "start.yaml")
    road = trapezoidal_cleat(0.010, 0.050, 45.0, 0.0, -0.8, 0.8)
    m = generate_run(
        p,
        road,
        RunSpec(p.tire.nominal_load, 0.01, -0.3, 0.3, 0.6 / (samples - 1), 5.0, "force", 1),
        "long",
        algorithm="fast",
    )
    write_run(
        d / "run_long.mcap",
        {"x": m.x, "z": m.z, "t": m.t, "fz": m.fz, "profile": (road.x, road.z)},
        layout="mcap",
        compression="zstd",
    )


def test_a_tyre_over_the_memory_limit_fails_with_the_limit_named_and_the_others_finish(tmp_path):
    cat = tmp_path / "cat"
    small_fleet(cat, 1, seed=22)
    _huge_tyre(cat, cat / "tyre_000", 400_001)  # its reading alone passes 300 MB within seconds
    out = tmp_path / "out"
    r = cli("batch", cat, "--out", out, "--workers", "1", "--memory-limit", "300MB", "--retries", "1", *FIT_ONLY)
    assert r.returncode == 1, r.stdout + r.stderr
    rows = summary(out)
    assert rows["tyre_000"]["status"] == "ok"
    st = rows["huge"]["status"]
    assert st.startswith("failed: engine: the tyre exceeded the worker memory limit (--memory-limit 300MB = "), st
    assert "on 2 attempt(s)" in st and "raise --memory-limit" in st
    assert "1 failed" in r.stdout.strip().splitlines()[-1]


def test_a_memory_limit_below_an_idle_worker_is_refused_before_anything_runs(tmp_path):
    cat = tmp_path / "cat"
    small_fleet(cat, 1, seed=23)
    r = cli("batch", cat, "--out", tmp_path / "out", "--workers", "1", "--memory-limit", "100MB", *FIT_ONLY)
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip().splitlines()[-1]
    assert "--memory-limit 100MB leaves no room for a tyre" in err and "before any tyre" in err, err
    assert not (tmp_path / "out" / "tyre_000").exists()
