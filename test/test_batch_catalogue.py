"""The batch's pieces without Dask: catalogues (folder and manifest), options, the content
hash, atomic per-tyre outputs, the summary's columns, the synthetic fleet, the progress lines."""

from __future__ import annotations

import io
import json
import os

import pytest
import yaml

from tire_enveloping.batch.catalogue import TyreOptions, content_hash, read_catalogue
from tire_enveloping.batch.errors import BatchError
from tire_enveloping.batch.fleet import FleetOptions, write_fleet
from tire_enveloping.batch.jobs import TyreOutcome
from tire_enveloping.batch.outputs import clean_stale, is_current, make_record, record_of, write_tyre
from tire_enveloping.batch.summary import rows
from tire_enveloping.progress import Progress

from batch_helpers import SMALL, small_fleet

TINY = FleetOptions(loads_per_tyre=1, speeds=(0.01,), dx=5e-3, span=0.2)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    out = tmp_path_factory.mktemp("fleet") / "cat"
    key = write_fleet(out, 2, seed=5, options=TINY, progress=False)
    return out, key


# ----------------------------------------------------------------------------- catalogues


def test_folder_catalogue_has_one_tyre_per_sub_folder_with_its_start_yaml_bags_and_options(fleet, tmp_path):
    cat_dir, key = fleet
    cat = read_catalogue(cat_dir)
    assert cat.kind == "folder"
    assert [t.name for t in cat.tyres] == [t["name"] for t in key["tyres"]]
    t0 = cat.tyres[0]
    assert t0.start.name == "start.yaml" and t0.problem is None
    assert [b.name for b in t0.bags] == [r["bag"] for r in key["tyres"][0]["runs"]]
    assert t0.options == TyreOptions()


def test_a_tyres_options_yaml_overrides_the_command_line(fleet, tmp_path):
    cat_dir, _ = fleet
    cat = tmp_path / "cat"
    import shutil

    shutil.copytree(cat_dir, cat)
    (cat / "tyre_000" / "options.yaml").write_text("form: thesis\nmaxiter: 7\neffects: softening,damping\n")
    c = read_catalogue(cat, TyreOptions(quick=True, maxiter=3))
    o0, o1 = c.tyres[0].options, c.tyres[1].options
    assert (o0.form, o0.maxiter, o0.effects, o0.quick) == ("thesis", 7, ("softening", "damping"), True)
    assert (o1.form, o1.maxiter, o1.effects, o1.quick) == ("nested", 3, None, True)


def test_manifest_lists_tyres_with_globs_defaults_and_per_tyre_options(fleet, tmp_path):
    cat_dir, _ = fleet
    m = tmp_path / "lab.yaml"
    m.write_text(
        yaml.safe_dump(
            {
                "defaults": {"quick": True},
                "tyres": [
                    {
                        "name": "A",
                        "start": str(cat_dir / "tyre_000" / "start.yaml"),
                        "bags": str(cat_dir / "tyre_000" / "*.mcap"),
                        "options": {"stages": ["cam"], "seed": 4},
                    },
                    {
                        "name": "B",
                        "start": str(cat_dir / "tyre_001" / "start.yaml"),
                        "bags": [str(p) for p in sorted((cat_dir / "tyre_001").glob("*.mcap"))],
                    },
                ],
            }
        )
    )
    c = read_catalogue(m, TyreOptions(maxiter=9))
    a, b = c.tyres
    assert c.kind == "manifest" and (a.name, b.name) == ("A", "B")
    assert a.bags == tuple(sorted((cat_dir / "tyre_000").glob("*.mcap")))
    assert (a.options.stages, a.options.seed, a.options.quick, a.options.maxiter) == (("cam",), 4, True, 9)
    assert (b.options.stages, b.options.quick) == (("cam", "softening", "joint"), True)


def test_missing_start_yaml_and_unmatched_bag_glob_are_the_tyres_problem_not_the_batchs(fleet, tmp_path):
    cat_dir, _ = fleet
    m = tmp_path / "lab.yaml"
    m.write_text(
        yaml.safe_dump(
            {
                "tyres": [
                    {"name": "nostart", "start": "nowhere/start.yaml", "bags": str(cat_dir / "tyre_000" / "*.mcap")},
                    {"name": "nobags", "start": str(cat_dir / "tyre_001" / "start.yaml"), "bags": "none_*.mcap"},
                ]
            }
        )
    )
    a, b = read_catalogue(m).tyres
    assert "start YAML nowhere/start.yaml not found" in a.problem
    assert "no bag matches none_*.mcap" in b.problem


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"tyres": [{"name": "a/b", "start": "s.yaml", "bags": "x"}]}, "tyre name 'a/b'"),
        (
            {"tyres": [{"name": "a", "start": "s.yaml", "bags": "x", "options": {"maxiters": 3}}]},
            "unknown option 'maxiters'",
        ),
        (
            {"tyres": [{"name": "a", "start": "s.yaml", "bags": "x", "options": {"quick": "yes"}}]},
            "'quick' must be true or false",
        ),
        (
            {"tyres": [{"name": "a", "start": "s.yaml", "bags": "x", "options": {"stages": "cam,fast"}}]},
            "unknown fit stage(s) fast",
        ),
        (
            {"tyres": [{"name": "a", "start": "s.yaml", "bags": "x"}, {"name": "a", "start": "s.yaml", "bags": "y"}]},
            "tyre name(s) a appear more than once",
        ),
        ({"tyre": []}, "a manifest is a mapping with a list 'tyres'"),
        ({"tyres": [{"name": "a", "bags": "x"}]}, "'start' (the start tyre YAML's path) is required"),
    ],
)
def test_a_malformed_manifest_is_one_error_naming_the_tyre_and_key(tmp_path, doc, message):
    m = tmp_path / "lab.yaml"
    m.write_text(yaml.safe_dump(doc))
    with pytest.raises(BatchError) as e:
        read_catalogue(m)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_content_hash_follows_bag_bytes_and_options_not_the_file_times(fleet, tmp_path):
    import shutil

    cat = tmp_path / "cat"
    shutil.copytree(fleet[0], cat)
    job = read_catalogue(cat).tyres[0]
    assert job.digest == content_hash(job)
    bag = job.bags[0]
    os.utime(bag, (1e9, 1e9))
    assert read_catalogue(cat).tyres[0].digest == job.digest
    data = bytearray(bag.read_bytes())
    data[-100] ^= 1
    bag.write_bytes(bytes(data))
    changed = read_catalogue(cat).tyres[0].digest
    assert changed != job.digest
    assert read_catalogue(cat, TyreOptions(seed=1)).tyres[0].digest not in (job.digest, changed)


# ----------------------------------------------------------------------------- outputs


def _outcome(job, status="ok", kind=""):
    o = TyreOutcome(job.name, job.digest, status=status, kind=kind, reason="" if status == "ok" else "broken")
    o.files = {"fitted.yaml": "a: 1\n", "log.txt": "done\n"}
    return o


def test_tyre_outputs_are_swapped_in_whole_and_a_current_record_is_recognised(fleet, tmp_path):
    job = read_catalogue(fleet[0]).tyres[0]
    out = tmp_path / "out"
    out.mkdir()
    write_tyre(out, job, _outcome(job), make_record(job, _outcome(job), run_id="r1", wall_s=1.0))
    assert sorted(p.name for p in (out / job.name).iterdir()) == ["batch.json", "fitted.yaml", "log.txt"]
    assert is_current(record_of(out, job.name), job, out)
    o2 = _outcome(job)
    o2.files = {"fitted.yaml": "a: 2\n"}
    write_tyre(out, job, o2, make_record(job, o2, run_id="r2", wall_s=1.0))
    assert (out / job.name / "fitted.yaml").read_text() == "a: 2\n"
    assert not (out / job.name / "log.txt").exists()  # the folder is replaced, not merged
    assert [p.name for p in out.iterdir()] == [job.name]  # no temporary folder left
    (out / job.name / "fitted.yaml").unlink()
    assert not is_current(record_of(out, job.name), job, out)  # a listed file is missing


def test_a_failure_on_the_inputs_is_current_but_an_engine_failure_is_tried_again(fleet, tmp_path):
    job = read_catalogue(fleet[0]).tyres[0]
    out = tmp_path / "out"
    out.mkdir()
    for kind, current in (("input", True), ("error", False)):
        o = _outcome(job, "failed", kind)
        write_tyre(out, job, o, make_record(job, o, run_id="r", wall_s=0.0))
        assert is_current(record_of(out, job.name), job, out) is current


def test_a_swap_cut_between_its_two_renames_is_put_back_on_the_next_run(tmp_path):
    out = tmp_path / "out"
    (out / ".old-tyre_007-abc123" / "previous").mkdir(parents=True)
    (out / ".old-tyre_007-abc123" / "previous" / "batch.json").write_text("{}")
    (out / ".tmp-tyre_008-xyz").mkdir()
    (out / ".summary.csv.q1w2.tmp").write_text("half")
    notes = clean_stale(out)
    assert (out / "tyre_007" / "batch.json").is_file()
    assert sorted(p.name for p in out.iterdir()) == ["tyre_007"]
    assert "restored tyre_007" in notes


def test_summary_has_the_moved_parameters_eps_per_stage_and_the_status_reason():
    ok = {
        "tyre": "t1",
        "status": "ok",
        "retries": 1,
        "worker": "tcp://w",
        "wall_s": 3.0,
        "values": {
            "runs": 2,
            "nominal_load_n": 4400.0,
            "eps_start_pct": 3.0,
            "eps_cam_pct": 0.5,
            "eps_softening_pct": 0.2,
            "diagnosis": "softening/global",
            "heldout_before_pct": 0.4,
            "heldout_after_pct": 0.1,
            "scoring": "heldout",
            "start_params": {"cam.a_e": 0.4, "cam.c_e": 1.5, "softening.deadband": 2e-5},
            "fitted_params": {"cam.a_e": 0.41, "cam.c_e": 1.5, "softening.deadband": 2e-5},
        },
        "seconds": {"fit": 1.0, "diagnose": 2.0},
    }
    bad = {"tyre": "t2", "status": "failed", "stage": "bags", "reason": "x.mcap: is not an MCAP file"}
    cols, table = rows([ok, bad])
    assert cols[:5] == ["tyre", "status", "nominal_load_n", "runs", "cam.a_e"]
    assert "cam.c_e" not in cols and "softening.deadband" not in cols  # not moved by any fit
    assert cols.index("eps_start_pct") < cols.index("eps_cam_pct") < cols.index("eps_softening_pct")
    for c in ("diagnosis", "heldout_before_pct", "heldout_after_pct", "wall_s", "worker", "retries"):
        assert c in cols
    assert table[0]["cam.a_e"] == 0.41 and table[0]["retries"] == 1
    assert table[1]["status"] == "failed: bags: x.mcap: is not an MCAP file"
    assert table[1]["cam.a_e"] is None


# ----------------------------------------------------------------------------- the fleet


def test_fleet_writes_a_catalogue_the_batch_reads_and_an_answer_key(fleet):
    cat_dir, key = fleet
    assert json.loads((cat_dir / "fleet.json").read_text()) == key
    for t in key["tyres"]:
        d = cat_dir / t["name"]
        assert (d / "start.yaml").is_file() and (d / "runs.yaml").is_file()
        assert sorted(p.name for p in d.glob("*.mcap")) == sorted(r["bag"] for r in t["runs"])
        assert set(t["effects"]) <= {"softening", "hysteresis", "damping"}
        for eff in t["effects"]:
            assert t["params"][f"{eff}.enabled"] is True
    from tire_enveloping.model import load_params

    start = load_params(cat_dir / key["tyres"][0]["name"] / "start.yaml")
    assert start.enabled_effects() == []
    assert start.tire.vertical_stiffness == pytest.approx(
        key["tyres"][0]["params"]["tire.vertical_stiffness"], rel=1e-12
    )


def test_fleet_tyre_i_depends_on_the_seed_and_i_only(fleet, tmp_path):
    cat_dir, key = fleet
    key1 = write_fleet(tmp_path / "one", 1, seed=5, options=TINY, progress=False)
    assert key1["tyres"][0]["params"] == key["tyres"][0]["params"]
    other = write_fleet(tmp_path / "other", 1, seed=6, options=TINY, progress=False)
    assert other["tyres"][0]["params"] != key["tyres"][0]["params"]


def test_fleet_refuses_an_existing_folder_and_leaves_nothing_when_it_fails(tmp_path):
    (tmp_path / "there").mkdir()
    with pytest.raises(FileExistsError):
        write_fleet(tmp_path / "there", 1, options=TINY, progress=False)
    with pytest.raises(BatchError):
        write_fleet(tmp_path / "bad", 1, options=FleetOptions(loads_per_tyre=0), progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["there"]


def test_small_fleet_has_the_test_size(tmp_path):
    key = small_fleet(tmp_path / "s", 1)
    runs = key["tyres"][0]["runs"]
    assert len(runs) == 2 and {r["speed_mps"] for r in runs} == set(SMALL.speeds)
    assert all(r["samples"] == 301 for r in runs)


# ----------------------------------------------------------------------------- progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_lines_are_printed_above_the_bar_on_a_terminal_and_alone_elsewhere():
    err, out = _Tty(), io.StringIO()
    with Progress(2, "batch", stream=err) as bar:
        bar.update(1, "t1")
        bar.write("[1/2] t1 ok", stream=out)
    assert out.getvalue() == "[1/2] t1 ok\n"
    assert "[#" in err.getvalue() and "\r" in err.getvalue()
    plain_err, plain_out = io.StringIO(), io.StringIO()
    with Progress(2, "batch", stream=plain_err) as bar:
        bar.update(1)
        bar.write("[1/2] t1 ok", stream=plain_out)
    assert plain_out.getvalue() == "[1/2] t1 ok\n" and plain_err.getvalue() == ""


def test_a_second_batch_into_the_same_output_folder_is_refused(fleet, tmp_path):
    from tire_enveloping.batch.engine import _locked, run_batch

    out = tmp_path / "out"
    out.mkdir()
    cat = read_catalogue(fleet[0])
    with _locked(out):
        with pytest.raises(BatchError) as e:
            run_batch(cat, out, say=lambda s: None)
    assert f"another batch is writing into {out} (pid {os.getpid()})" in str(e.value)
    assert sorted(p.name for p in out.iterdir()) == [".batch.lock"]


def test_a_tyre_may_not_take_the_name_of_the_batchs_own_outputs(fleet, tmp_path):
    m = tmp_path / "lab.yaml"
    m.write_text(yaml.safe_dump({"tyres": [{"name": "index.html", "start": "s.yaml", "bags": "x"}]}))
    with pytest.raises(BatchError, match="the name of one of the batch's own outputs"):
        read_catalogue(m)
