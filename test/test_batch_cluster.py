"""`tire-enveloping batch --scheduler` on a real Dask cluster on loopback: a `dask scheduler`
and `dask worker` processes started from the venv's console scripts, as a lab would run them.

Pinned: a worker SIGKILLed mid-run has its tyre rerun on the other worker and every tyre's
result arrives (the summary counts the rerun); a worker that cannot import the project is
named before anything runs; an input the workers cannot read is named with the worker.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tire_enveloping.batch.catalogue import TyreJob, TyreOptions, read_catalogue
from tire_enveloping.batch.engine import check_workers
from tire_enveloping.batch.errors import BatchError

from batch_helpers import BIN, FIT_ONLY, env, popen, cli, hidden_leftovers, small_fleet, summary

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]  # a loaded machine may take long
START_S = 60.0


class Cluster:
    """A scheduler on 127.0.0.1 and named workers, each its own process (no nanny: a killed
    worker stays dead, as a lost machine would)."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.procs: dict[str, subprocess.Popen] = {}
        log = (tmp / "scheduler.log").open("w")
        self.procs["scheduler"] = subprocess.Popen(
            [
                str(BIN / "dask"),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(self.file),
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env(),
        )
        end = time.monotonic() + START_S
        while not self.file.is_file() and time.monotonic() < end:
            time.sleep(0.1)
        assert self.file.is_file(), (tmp / "scheduler.log").read_text()

    @property
    def address(self) -> str:
        return json.loads(self.file.read_text())["address"]

    def add_worker(self, name: str, *extra: str) -> None:
        log = (self.tmp / f"{name}.log").open("w")
        self.procs[name] = subprocess.Popen(
            [
                str(BIN / "dask"),
                "worker",
                "--scheduler-file",
                str(self.file),
                "--name",
                name,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                *extra,
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env(),
        )

    def wait_for(self, names: set[str]) -> dict[str, str]:
        """Worker name -> address once every named worker is connected."""
        from distributed import Client

        with Client(self.address, timeout=START_S) as c:
            end = time.monotonic() + START_S
            while time.monotonic() < end:
                got = {w["name"]: a for a, w in c.scheduler_info(n_workers=-1)["workers"].items()}
                if names <= set(got):
                    return got
                time.sleep(0.2)
        raise AssertionError(f"workers {names} did not connect: {[(self.tmp / f'{n}.log').read_text() for n in names]}")

    def close(self) -> None:
        for name, p in reversed(list(self.procs.items())):
            if p.poll() is None:
                p.terminate()
        for p in self.procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    cat = tmp_path_factory.mktemp("cluster") / "cat"
    small_fleet(cat, 4, seed=11)
    return cat


def _wait_until_busy(scheduler: str, worker: str, timeout: float = 120.0) -> None:
    """Return once the scheduler has a task processing on ``worker`` (a fixed sleep was a
    guess at how long a fit takes: faster fits left the worker idle when it was killed)."""
    from distributed import Client

    with Client(scheduler, timeout=30) as c:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if c.processing(workers=[worker]).get(worker):
                return
            time.sleep(0.02)
    raise AssertionError(f"worker {worker} never held a task within {timeout:.0f} s")


def test_a_worker_killed_mid_run_has_its_tyre_rerun_and_every_tyre_finishes(cluster, catalogue, tmp_path):
    cluster.add_worker("w1")
    cluster.add_worker("w2")
    addrs = cluster.wait_for({"w1", "w2"})
    out = tmp_path / "out"
    p = popen("batch", catalogue, "--out", out, "--scheduler", cluster.file, *FIT_ONLY)
    lines = []
    killed_at = None
    for line in p.stdout:
        lines.append(line)
        if line.startswith("[1/4]") and killed_at is None:
            _wait_until_busy(cluster.address, addrs["w1"])  # w1 holds a tyre: kill it mid-run
            cluster.procs["w1"].send_signal(signal.SIGKILL)
            killed_at = len(lines)
    rc = p.wait(timeout=1500)
    text = "".join(lines) + p.stderr.read()
    assert killed_at is not None, text
    assert cluster.procs["w1"].wait(timeout=10) == -signal.SIGKILL
    assert rc == 0, text
    rows = summary(out)
    assert sorted(rows) == ["tyre_000", "tyre_001", "tyre_002", "tyre_003"]
    assert all(r["status"] == "ok" for r in rows.values()), rows
    rerun = [t for t, r in rows.items() if int(r["retries"]) >= 1]
    assert rerun, text  # the killed worker's tyre ran again ...
    for t in rerun:
        assert rows[t]["worker"] == addrs["w2"]  # ... on the worker that was left
    assert "rerun 1x after its worker died" in text
    assert not hidden_leftovers(out)


def test_a_worker_that_cannot_import_the_project_is_named_and_nothing_runs(cluster, catalogue, tmp_path):
    block = tmp_path / "no_project.py"
    block.write_text("import sys\nsys.modules['tire_enveloping'] = None   # as if it were not installed\n")
    cluster.add_worker("bare", "--preload", str(block))
    addrs = cluster.wait_for({"bare"})
    out = tmp_path / "out"
    r = cli("batch", catalogue, "--out", out, "--scheduler", cluster.address, *FIT_ONLY, timeout=600)
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip().splitlines()[-1]
    assert f"worker {addrs['bare']}" in err and "cannot import tire_enveloping" in err, err
    assert "install the project" in err
    assert not any(p.is_dir() for p in out.glob("tyre_*"))


def test_an_input_the_workers_cannot_read_is_named_with_the_worker(cluster, catalogue):
    from distributed import Client

    cluster.add_worker("w1")
    addrs = cluster.wait_for({"w1"})
    good = read_catalogue(catalogue).tyres[0]
    missing = Path("/nonexistent/for/the/workers/run.mcap")
    job = TyreJob("x", good.start, (*good.bags, missing), TyreOptions(), "test")
    with Client(cluster.address, timeout=START_S) as c:
        with pytest.raises(BatchError) as e:
            check_workers(c, [job])
        assert check_workers(c, [good])[addrs["w1"]]["unreadable"] == []
    msg = str(e.value)
    assert f"worker {addrs['w1']}" in msg and str(missing) in msg and "cannot read 1 of the" in msg


def test_an_unreachable_scheduler_is_one_line(catalogue, tmp_path):
    r = cli(
        "batch",
        catalogue,
        "--out",
        tmp_path / "out",
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--timeout",
        "3",
        *FIT_ONLY,
        timeout=600,
    )
    assert r.returncode == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr.strip().splitlines()[-1]
