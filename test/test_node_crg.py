"""The node on OpenCRG roads (road.crg_file): bad files refused at start with one line and exit
status 2, or rejected at a parameter change with the previous road kept; a pose where the
border mode gives no height is rejected with that reason."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from tire_enveloping.io.crg_write import write_crg
from tire_enveloping.model import fixed_axle_height
from tire_enveloping.ros.diagnostics import values_of

from test_node_3d import Rig

pytestmark = pytest.mark.dds

ROOT = Path(__file__).resolve().parents[1]
TXT = ROOT / "data" / "opencrg" / "crg-txt"
NODE = str(Path(sys.executable).with_name("tire_enveloping_node"))


def run_node(*params: str) -> subprocess.CompletedProcess:
    args = [NODE, "--ros-args", "--params-file", str(ROOT / "config" / "tire_a.yaml")]
    for p in params:
        args += ["-p", p]
    return subprocess.run(args, capture_output=True, text=True, timeout=60)


def absurd_crg(tmp_path: Path) -> Path:
    z = np.zeros((20, 3))
    z[7, 1] = 1500.0
    return write_crg(tmp_path / "absurd.crg", z, du=0.1, v=[-1.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda tmp: tmp / "missing.crg", "no such file"),
        (lambda tmp: TXT / "testOptionBorderMode.crg", "which does not exist"),
        (lambda tmp: (tmp / "junk.crg").write_text("not a road\n") and tmp / "junk.crg", "not a readable OpenCRG file"),
        (absurd_crg, "exceeds 1000 m"),
    ],
)
def test_a_bad_crg_file_stops_the_node_at_start_with_one_line(tmp_path, make, needle):
    path = make(tmp_path)
    r = run_node(f"road.crg_file:={path}")
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "road.crg_file" in lines[0], r.stderr


def test_a_bad_crg_file_set_at_run_time_is_rejected_and_the_road_kept(ctx, tmp_path):  # noqa: F811
    rig = Rig(ctx, f"road.crg_file:={TXT / 'handmade_straight.crg'}")
    try:
        assert rig.node.health.profile_ok and rig.node.health.road_source == "crg"
        z = fixed_axle_height(3500, rig.node.params)
        rig.pose(5.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 0)
        assert rig.spin(lambda: len(rig.out["force"]) == 1)
        for bad in (tmp_path / "missing.crg", TXT / "testOptionBorderMode.crg", absurd_crg(tmp_path)):
            res = rig.node.set_parameters([Parameter("road.crg_file", value=str(bad))])[0]
            assert not res.successful and str(bad.name) in res.reason
        assert rig.node.get_parameter("road.crg_file").value.endswith("handmade_straight.crg")
        rig.pose(5.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 1)
        assert rig.spin(lambda: len(rig.out["force"]) == 2)
        assert rig.out["force"][1].wrench.force.z == rig.out["force"][0].wrench.force.z
        ok = rig.node.set_parameters([Parameter("road.crg_file", value=str(TXT / "handmade_banked.crg"))])[0]
        assert ok.successful and "handmade_banked" in rig.node._road.summary
    finally:
        rig.close()


def test_where_the_border_mode_gives_no_height_the_pose_is_rejected_with_that_reason(ctx):  # noqa: F811
    rig = Rig(ctx, f"road.crg_file:={TXT / 'handmade_straight.crg'}", "road.crg_border_mode_u:=none")
    try:
        z = fixed_axle_height(3500, rig.node.params)
        rig.pose(-50.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 0)  # far before the road's start
        s = rig.status(lambda s: int(values_of(s)["rejected_poses"]) >= 1)
        assert "no height" in values_of(s)["last_pose_rejection"]
        rig.pose(5.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 1)  # on the road: processed
        assert rig.spin(lambda: len(rig.out["force"]) == 1)
    finally:
        rig.close()
