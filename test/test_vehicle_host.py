"""The vehicle host: several wheel nodes in one process under their namespaces, one shared road
(one OpenCRG load, one road_surface and one road_profile subscription in the whole graph, one
road object for every wheel), a wheel's namespace moving its topics, bad host parameters
(namespaces and wheel names too) refused with one line naming the key."""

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

import tire_enveloping.io.crg as crg_io
from tire_enveloping.model import Model, fixed_axle_height, load_params
from tire_enveloping.model.pose import quaternion_from
from tire_enveloping.ros.node import StartupError
from tire_enveloping.ros.vehicle import VehicleHost, _params_base

from dds_helpers import endpoints, graph_probe, spin_until, wait_for
from test_node_3d import LATCHED, cleat_grid

pytestmark = pytest.mark.dds

ROOT = Path(__file__).resolve().parents[1]
WHEELS = ("front_left", "front_right", "rear_left")
EXAMPLE = ROOT / "config" / "vehicle_example.yaml"
EXAMPLE_WHEELS = ("front_left", "front_right", "rear_left", "rear_right")
HOST = ("/", "tire_enveloping_vehicle")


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


def pose_msg(x: float, y: float, z: float, q: tuple[float, float, float, float], sec: int) -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id = "road"
    m.header.stamp.sec = sec
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = map(float, q)
    return m


def test_the_example_vehicle_loads_its_crg_once_and_one_host_subscription_serves_four_wheels(
    ctx,  # noqa: F811
    monkeypatch,
):
    """config/vehicle_example.yaml itself: four wheels with 10 rows each on the Belgian block;
    the OpenCRG loader runs once and every wheel holds that one road; in the graph (seen from
    another participant) road_surface and road_profile have one subscription each, the host's,
    and no wheel subscribes to any road topic; each wheel answers on that road."""
    loads: list[tuple[str, dict]] = []
    real_load = crg_io.load_crg

    def counting_load(path, **kw):
        loads.append((str(path), kw))
        return real_load(path, **kw)

    monkeypatch.setattr(crg_io, "load_crg", counting_load)
    args = ["--ros-args", "--params-file", str(EXAMPLE)]
    host = VehicleHost(context=ctx, cli_args=args, base=_params_base(args))
    client = rclpy.create_node("vehicle_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (*host.nodes(), client):
        ex.add_node(n)
    try:
        assert [w.get_fully_qualified_name() for w in host.wheels] == [f"/{w}/{w}" for w in EXAMPLE_WHEELS]
        assert [w.params.cam.n_width for w in host.wheels] == [10] * 4
        assert [w.params.tire.width for w in host.wheels] == [0.195] * 4
        assert len(loads) == 1, f"the OpenCRG file is loaded once for the vehicle, got {loads}"
        assert loads[0][0].endswith("belgian_block.crg") and loads[0][1]["border_mode_u"] == "repeat"
        road = host.road
        assert road is not None and road.source == "crg"
        for w in host.wheels:
            assert w._road is road and w._stepper.model.surface is road.road, w.get_name()
            assert w.health.road_source == "crg" and w.health.profile_ok

        with graph_probe(ctx) as probe:
            road_topics = ("/road_surface", "/road_profile")

            def discovered() -> bool:
                if any(endpoints(probe.get_subscriptions_info_by_topic(t)) != [HOST] for t in road_topics):
                    return False
                return all(
                    endpoints(probe.get_publishers_info_by_topic(f"/{w}/contact_force")) == [(f"/{w}", w)]
                    and {t for t, _ in probe.get_subscriber_names_and_types_by_node(w, f"/{w}")}
                    == {f"/{w}/wheel_center"}
                    for w in EXAMPLE_WHEELS
                )

            assert wait_for(discovered, 30.0), [
                (t, endpoints(probe.get_subscriptions_info_by_topic(t))) for t in road_topics
            ]
            names = {t for t, _ in probe.get_topic_names_and_types()}
            assert {t for t in names if t.endswith(("road_surface", "road_profile"))} == set(road_topics)
            for t in road_topics:
                assert probe.count_subscribers(t) == 1, t
            for w in EXAMPLE_WHEELS:
                subs = {t for t, _ in probe.get_subscriber_names_and_types_by_node(w, f"/{w}")}
                assert subs == {f"/{w}/wheel_center"}, (w, subs)

        got: dict[str, list[WrenchStamped]] = {w: [] for w in EXAMPLE_WHEELS}
        for w in EXAMPLE_WHEELS:
            client.create_subscription(WrenchStamped, f"/{w}/contact_force", lambda m, w=w: got[w].append(m), 10)
        surf = road.road
        u0, u1 = surf.u_range
        (xr, yr, hd) = surf.reference_line(np.array([u0 + 3.0, u0 + 3.0, u0 + 7.0, u0 + 7.0]))
        lateral = np.array([0.8, -0.8, 0.8, -0.8])  # left and right wheels, front and rear axle
        x, y = xr - lateral * np.sin(hd), yr + lateral * np.cos(hd)
        z = fixed_axle_height(3500, host.wheels[0].params) + surf.height(x, y)
        for k, w in enumerate(EXAMPLE_WHEELS):
            pub = client.create_publisher(PoseStamped, f"/{w}/wheel_center", 10)
            assert spin_until(ex, lambda: pub.get_subscription_count() >= 1)
            pub.publish(pose_msg(x[k], y[k], z[k], quaternion_from(float(hd[k]), 0.0, 0.0), 1))
            assert spin_until(ex, lambda: len(got[w]) == 1, 30.0), w
        for k, w in enumerate(EXAMPLE_WHEELS):
            wheel = host.wheels[k]
            want = Model(wheel.params, surf).simulate_poses(
                x[k : k + 1], y[k : k + 1], z[k : k + 1], hd[k : k + 1], 0.0, np.ones(1)
            )
            assert got[w][0].wrench.force.z == pytest.approx(float(want.fz[0]), abs=1e-9), w
        assert len(loads) == 1  # answering loaded nothing more
    finally:
        client.destroy_node()
        host.destroy_node()


def test_a_wheel_namespace_puts_that_wheels_topics_under_it(ctx, tmp_path):  # noqa: F811
    """vehicle.front_left.namespace: /car/fl: the pose goes to /car/fl/wheel_center and the
    answer comes on /car/fl/contact_force; nothing is left under /front_left."""
    yaml = vehicle_yaml(tmp_path, **{"vehicle.front_left.namespace": "/car/fl"})
    host = VehicleHost(context=ctx, cli_args=["--ros-args", "--params-file", str(yaml)])
    client = rclpy.create_node("vehicle_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (*host.nodes(), client):
        ex.add_node(n)
    try:
        assert [w.get_fully_qualified_name() for w in host.wheels] == [
            "/car/fl/front_left",
            "/front_right/front_right",
            "/rear_left/rear_left",
        ]
        grid, msg = cleat_grid(0.3)
        client.create_publisher(RoadSurface, "/road_surface", LATCHED).publish(msg)
        assert spin_until(ex, lambda: all(w.health.profile_ok for w in host.wheels))
        got: dict[str, list[WrenchStamped]] = {"/car/fl": [], "/front_left": []}
        for ns in got:
            client.create_subscription(WrenchStamped, f"{ns}/contact_force", lambda m, ns=ns: got[ns].append(m), 10)
        pub = client.create_publisher(PoseStamped, "/car/fl/wheel_center", 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1)
        assert client.count_subscribers("/front_left/wheel_center") == 0
        assert client.count_publishers("/front_left/contact_force") == 0
        assert endpoints(client.get_publishers_info_by_topic("/car/fl/contact_force")) == [("/car/fl", "front_left")]
        z = fixed_axle_height(3500, host.wheels[0].params)
        pub.publish(pose_msg(-0.01, 0.02, z, (0.0, 0.0, 0.0, 1.0), 1))
        assert spin_until(ex, lambda: len(got["/car/fl"]) == 1, 30.0)
        want = Model(host.wheels[0].params, grid).simulate_poses(
            np.array([-0.01]), np.array([0.02]), np.array([z]), 0.0, 0.0, np.ones(1)
        )
        assert got["/car/fl"][0].wrench.force.z == pytest.approx(float(want.fz[0]), abs=1e-9)
        assert got["/car/fl"][0].wrench.force.z > 3500.0  # on the cleat, more than the static load
        assert got["/front_left"] == []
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
        ({"vehicle.front_left.namespace": "car/fl"}, "'vehicle.front_left.namespace' must be an absolute namespace"),
        ({"vehicle.front_left.namespace": "'/car fl'"}, "'vehicle.front_left.namespace' is not a valid namespace"),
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


@pytest.mark.parametrize(
    "wheel, namespace, needle",
    [
        ("front_left", "/car fl", "'vehicle.front_left.namespace' is not a valid namespace"),
        ("front_left", "/car//fl", "'vehicle.front_left.namespace' is not a valid namespace"),
        ("front-left", "", "'vehicle.wheels' entry 'front-left' is not a valid node name"),
    ],
)
def test_a_wheel_name_or_namespace_rclpy_refuses_exits_2_with_one_line(tmp_path, wheel, namespace, needle):
    """Names rclpy would refuse with a traceback (exit 1) are the host's bad parameters: one line, exit 2."""
    lines = ["/**:", "  ros__parameters:", f"    vehicle.wheels: [{wheel}]"]
    lines.append(f"    vehicle.{wheel}.params_file: {ROOT / 'config' / 'tire_a.yaml'}")
    if namespace:
        lines.append(f"    vehicle.{wheel}.namespace: '{namespace}'")
    bad = tmp_path / "vehicle.yaml"
    bad.write_text("\n".join(lines) + "\n")
    r = subprocess.run(
        [str(Path(sys.executable).with_name("tire_enveloping_vehicle")), "--ros-args", "--params-file", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
