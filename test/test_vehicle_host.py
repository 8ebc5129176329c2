"""The vehicle host: several wheel nodes in one process under their namespaces, one shared road
(one road_surface subscription, one object for every wheel), bad host parameters refused with
one line naming the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from geometry_msgs.msg import PoseStamped, WrenchStamped
from tire_enveloping_msgs.msg import RoadSurface

from tire_enveloping.model import Model, fixed_axle_height, load_params
from tire_enveloping.ros.node import StartupError
from tire_enveloping.ros.vehicle import VehicleHost

from dds_helpers import spin_until
from test_node_3d import LATCHED, cleat_grid

pytestmark = pytest.mark.dds

ROOT = Path(__file__).resolve().parents[1]
WHEELS = ("front_left", "front_right", "rear_left")


def vehicle_yaml(tmp_path: Path, **extra: str) -> Path:
    lines = ["/**:", "  ros__parameters:", f"    vehicle.wheels: [{', '.join(WHEELS)}]"]
    for w in WHEELS:
        lines.append(f"    vehicle.{w}.params_file: {ROOT / 'config' / 'tire_a.yaml'}")
    lines.append("    vehicle.rear_left.n_width: 10")
    lines.append("    vehicle.rear_left.width: 0.2")
    lines += [f"    {k}: {v}" for k, v in extra.items()]
    p = tmp_path / "vehicle.yaml"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_wheels_share_one_road_and_answer_under_their_namespaces(ctx, tmp_path):  # noqa: F811
    host = VehicleHost(context=ctx, cli_args=["--ros-args", "--params-file", str(vehicle_yaml(tmp_path))])
    client = rclpy.create_node("vehicle_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (*host.nodes(), client):
        ex.add_node(n)
    try:
        assert [w.get_fully_qualified_name() for w in host.wheels] == [f"/{w}/{w}" for w in WHEELS]
        assert [w.params.cam.n_width for w in host.wheels] == [1, 1, 10]
        grid, msg = cleat_grid(0.3)
        client.create_publisher(RoadSurface, "/road_surface", LATCHED).publish(msg)
        assert spin_until(ex, lambda: all(w.health.profile_ok for w in host.wheels))
        roads = {id(w._stepper.model.surface) for w in host.wheels}
        assert len(roads) == 1, "every wheel runs on the one road object the host received"
        got: dict[str, list[float]] = {w: [] for w in WHEELS}
        pubs = {}
        for w in WHEELS:
            client.create_subscription(
                WrenchStamped, f"/{w}/contact_force", lambda m, w=w: got[w].append(m.wrench.force.z), 100
            )
            pubs[w] = client.create_publisher(PoseStamped, f"/{w}/wheel_center", 100)
        p = load_params(ROOT / "config" / "tire_a.yaml")
        z = fixed_axle_height(3500, p)
        xs = np.linspace(-0.2, 0.2, 41)
        for k, x in enumerate(xs):
            for w in ("front_left", "rear_left"):
                m = PoseStamped()
                m.header.frame_id = "road"
                m.header.stamp.sec = k + 1
                m.pose.position.x, m.pose.position.z = float(x), z
                m.pose.orientation.w = 1.0
                pubs[w].publish(m)
            assert spin_until(ex, lambda: len(got["front_left"]) == k + 1 and len(got["rear_left"]) == k + 1)
        assert got["front_right"] == []
        t = np.arange(1, xs.size + 1, dtype=float)
        for w, n_width in (("front_left", 1), ("rear_left", 10)):
            pw = host.wheels[WHEELS.index(w)].params
            want = Model(pw, grid).simulate_poses(xs, 0.0, z, 0.0, 0.0, t).fz
            np.testing.assert_allclose(got[w], want, rtol=0, atol=1e-9, err_msg=w)
        assert not np.allclose(got["front_left"], got["rear_left"])  # 1 row vs 10 rows
    finally:
        client.destroy_node()
        host.destroy_node()


@pytest.mark.parametrize(
    "extra, needle",
    [
        ({"vehicle.front_left.tyre": "x.yaml"}, "unknown parameter 'vehicle.front_left.tyre'"),
        ({"vehicle.middle.params_file": "x.yaml"}, "unknown parameter 'vehicle.middle.params_file'"),
        ({"vehicle.front_left.params_file": "/no/such/tyre.yaml"}, "no such parameter file"),
        ({"wheels": "[a]"}, "unknown parameter 'wheels'"),
        ({"road.crg_file": "/no/such/road.crg"}, "road.crg_file"),
    ],
)
def test_bad_host_parameters_stop_it_naming_the_key(ctx, tmp_path, extra, needle):  # noqa: F811
    with pytest.raises(StartupError, match=needle.replace(".", r"\.").replace("(", r"\(")):
        VehicleHost(context=ctx, cli_args=["--ros-args", "--params-file", str(vehicle_yaml(tmp_path, **extra))])


def test_the_console_script_exits_2_with_one_line(tmp_path):
    bad = vehicle_yaml(tmp_path, **{"vehicle.front_left.n_width": "99"})
    r = subprocess.run(
        [str(Path(sys.executable).with_name("tire_enveloping_vehicle")), "--ros-args", "--params-file", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "cam.n_width" in r.stderr
