"""The node on 3D roads over real DDS (in-process, one rclpy Context): full wheel poses on a
road_surface grid equal the model's batch run, bad quaternions and bad grids are rejected with
their reason while the previous road stays, poses off the grid are processed flat at the edge and
warned about at WARN, the road and output topics carry the contract's QoS."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState, RoadSurface

from tire_enveloping.model import Model, fixed_axle_height, trapezoidal_cleat
from tire_enveloping.model.pose import quaternion_from
from tire_enveloping.model.surface import GridSurface
from tire_enveloping.ros.diagnostics import values_of
from tire_enveloping.ros.node import EnvelopingNode

from dds_helpers import endpoints, graph_probe, spin_until, wait_for

pytestmark = pytest.mark.dds

ROOT = Path(__file__).resolve().parents[1]
TIRE_A = ROOT / "config" / "tire_a.yaml"
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
RES = 0.005
NX = NY = 241  # -0.6 .. 0.6 m


def cleat_grid(theta: float = 0.5) -> tuple[GridSurface, RoadSurface]:
    prof = trapezoidal_cleat()
    xs = -0.6 + RES * np.arange(NX)
    X, Y = np.meshgrid(xs, xs)
    z = prof.height(X * math.cos(theta) + Y * math.sin(theta)).ravel()
    msg = RoadSurface(
        origin_x=-0.6, origin_y=-0.6, resolution_x=RES, resolution_y=RES, size_x=NX, size_y=NY, z=z.tolist()
    )
    msg.header.frame_id = "road"
    return GridSurface(-0.6, -0.6, RES, RES, NX, NY, z), msg


class Rig:
    """The node plus a client node in one Context: publishes roads and poses, collects outputs."""

    def __init__(self, context: rclpy.Context, *overrides: str) -> None:
        args = ["--ros-args", "--params-file", str(TIRE_A), "-p", "node.diagnostics_period:=0.05"]
        for o in overrides:
            args += ["-p", o]
        self.node = EnvelopingNode(context=context, cli_args=args)
        self.client = rclpy.create_node("rig_3d", context=context)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.node)
        self.ex.add_node(self.client)
        c = self.client
        self.pub_pose = c.create_publisher(PoseStamped, "wheel_center", 100)
        self.pub_surface = c.create_publisher(RoadSurface, "road_surface", LATCHED)
        self.out: dict[str, list] = {"plane": [], "state": [], "contact": [], "force": []}
        for topic, typ, key in (
            ("effective_road_plane", EffectiveRoadPlane, "plane"),
            ("enveloping_state", EnvelopingState, "state"),
            ("contact_force", WrenchStamped, "contact"),
            ("vertical_force", WrenchStamped, "force"),
        ):
            c.create_subscription(typ, topic, lambda m, k=key: self.out[k].append(m), 1000)
        self.diag: list = []
        c.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diag.append(m.status[0]), 100)

    def close(self) -> None:
        self.node.destroy_node()
        self.client.destroy_node()

    def spin(self, done, deadline: float = 30.0) -> bool:
        return spin_until(self.ex, done, deadline)

    def pose(self, x: float, y: float, z: float, q: tuple[float, float, float, float], k: int) -> None:
        m = PoseStamped()
        m.header.frame_id = "road"
        m.header.stamp.sec, m.header.stamp.nanosec = 1 + k // 1000, (k % 1000) * 1_000_000
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = map(float, q)
        self.pub_pose.publish(m)

    def status(self, pred, deadline: float = 30.0):
        start = len(self.diag)
        ok = self.spin(lambda: any(pred(s) for s in self.diag[start:]), deadline)
        assert ok, f"no /diagnostics report matched; last: {self.diag[-1].message if self.diag else None}"
        return next(s for s in self.diag[start:] if pred(s))


@pytest.fixture
def rig(ctx):  # noqa: F811
    r = Rig(ctx, "cam.n_width:=10", "tire.width:=0.2")
    yield r
    r.close()


def test_full_poses_on_a_road_surface_equal_the_models_batch_run(rig):
    grid, msg = cleat_grid(0.5)
    rig.pub_surface.publish(msg)
    assert rig.spin(lambda: rig.node.health.profile_ok)
    p = rig.node.params
    n = 240
    d = np.linspace(-0.3, 0.3, n)
    psi = 0.3 + 0.1 * np.sin(np.linspace(0, 2, n))
    gam = 0.02 * np.cos(np.linspace(0, 3, n))
    x, y = d * np.cos(0.3), d * np.sin(0.3) + 0.01
    z = fixed_axle_height(3500, p) + 0.001 * np.sin(np.linspace(0, 4, n))
    for k in range(n):  # one at a time: the node's queue is 10 deep
        rig.pose(x[k], y[k], z[k], quaternion_from(float(psi[k]), float(gam[k]), 0.1 * k), k)
        assert rig.spin(
            lambda: (
                len(rig.out["contact"]) == k + 1 and len(rig.out["state"]) == k + 1 and len(rig.out["plane"]) == k + 1
            )
        )
    t = np.array([1 + k // 1000 + (k % 1000) * 1e-3 for k in range(n)])
    want = Model(p, grid).simulate_poses(x, y, z, psi, gam, t)
    planes = rig.out["plane"]
    for f in (
        "height",
        "slope",
        "curvature",
        "deflection",
        "contact_half_length",
        "tandem_base",
        "front_cam_z",
        "rear_cam_z",
        "y",
        "heading",
        "inclination",
        "banking",
        "normal_x",
        "normal_y",
        "normal_z",
    ):
        np.testing.assert_allclose(
            [getattr(m, f) for m in planes], getattr(want.plane, f), rtol=0, atol=1e-9, err_msg=f
        )
    np.testing.assert_allclose(np.array([m.row_heights for m in planes]), want.plane.row_heights, atol=1e-12)
    np.testing.assert_allclose([m.fz for m in rig.out["state"]], want.fz, rtol=0, atol=1e-9)
    assert np.abs(want.plane.banking).max() > 1e-3  # the oblique cleat banks the plane
    for m, pl, fz in zip(rig.out["contact"], planes, want.fz):
        h = np.array([math.cos(pl.heading), math.sin(pl.heading)])
        lv = np.array([-math.sin(pl.heading), math.cos(pl.heading)])
        f = fz * (-math.tan(pl.slope) * h - math.tan(pl.banking) * lv)
        assert m.wrench.force.z == m.wrench.force.z and m.wrench.force.z == pytest.approx(fz, abs=1e-9)
        assert (m.wrench.force.x, m.wrench.force.y) == pytest.approx(tuple(f), abs=1e-9)


@pytest.mark.parametrize(
    "q, reason",
    [
        ((0.0, 0.0, math.nan, 1.0), "non-finite orientation quaternion"),
        ((0.0, 0.0, 0.0, 1.002), "not unit"),
        ((math.sin(0.75), 0.0, 0.0, math.cos(0.75)), "spin axis nearly vertical"),  # 86 deg about x
    ],
)
def test_bad_quaternions_are_rejected_with_their_reason(rig, q, reason):
    _, msg = cleat_grid()
    rig.pub_surface.publish(msg)
    assert rig.spin(lambda: rig.node.health.profile_ok)
    z = fixed_axle_height(3500, rig.node.params)
    rig.pose(-0.2, 0.0, z, q, 0)
    s = rig.status(lambda s: int(values_of(s)["rejected_poses"]) >= 1)
    assert reason in values_of(s)["last_pose_rejection"]
    rig.pose(-0.2, 0.0, z, (0.0, 0.0, 0.0, 1.0005), 1)  # within 1e-3 of unit: normalised, processed
    assert rig.spin(lambda: len(rig.out["force"]) == 1)
    assert rig.node.health.processed == 1


@pytest.mark.parametrize(
    "changes, reason",
    [
        ({"origin_x": math.nan}, "origin_x must be finite"),
        ({"origin_y": math.nan}, "origin_y must be finite"),
        ({"resolution_x": math.inf}, "resolution_x must be finite"),
        ({"resolution_x": math.nan}, "resolution_x must be finite"),
        ({"resolution_y": -math.inf}, "resolution_y must be finite"),
        ({"resolution_x": -1.0}, "resolution_x must be > 0"),
        ({"resolution_y": 0.0}, "resolution_y must be > 0"),
        ({"size_x": 1}, "size_x must be >= 2"),
        ({"size_y": 1}, "size_y must be >= 2"),
        ({"size_y": NY + 1}, "size_x * size_y"),
        ({"z": "nan"}, "non-finite z"),
        # 5e7 nodes with 3 heights: refused on the size, before the heights are read
        ({"size_x": 10_000, "size_y": 5_001, "z": [0.0, 0.0, 0.0]}, "more than the 50000000 allowed"),
    ],
    ids=lambda v: (
        ",".join(f"{k}={'3 values' if isinstance(x, list) else x}" for k, x in v.items()) if isinstance(v, dict) else ""
    ),
)
def test_bad_road_surfaces_are_rejected_and_the_previous_road_kept(rig, changes, reason):
    _, good = cleat_grid()
    rig.pub_surface.publish(good)
    assert rig.spin(lambda: rig.node.health.profile_ok)
    z = fixed_axle_height(3500, rig.node.params)
    rig.pose(-0.02, 0.0, z, (0.0, 0.0, 0.0, 1.0), 0)
    assert rig.spin(lambda: len(rig.out["force"]) == 1)
    _, bad = cleat_grid()
    for field, value in changes.items():
        if value == "nan":
            zz = list(bad.z)
            zz[1000] = math.nan
            bad.z = zz
        else:
            setattr(bad, field, value)
    rig.pub_surface.publish(bad)
    s = rig.status(lambda s: int(values_of(s)["rejected_profiles"]) >= 1)
    assert reason in values_of(s)["last_profile_rejection"] and "previous road kept" in s.message
    assert s.level == DiagnosticStatus.ERROR
    assert values_of(s)["road_source"] == "grid" and values_of(s)["accepted_profiles"] == "1"
    rig.pose(-0.02, 0.0, z, (0.0, 0.0, 0.0, 1.0), 1)
    assert rig.spin(lambda: len(rig.out["force"]) == 2)
    assert rig.out["force"][1].wrench.force.z == rig.out["force"][0].wrench.force.z
    assert rig.out["force"][0].wrench.force.z > 3600.0  # on the cleat: the old road, not a flat one


def test_a_grid_of_more_than_5e7_nodes_is_refused_before_its_heights_are_read():
    from tire_enveloping.model.surface import SurfaceError

    with pytest.raises(SurfaceError, match="more than the 50000000 allowed"):
        GridSurface(0.0, 0.0, 0.01, 0.01, 10_000, 5_001, np.zeros(3))


def tilted_grid() -> tuple[GridSurface, RoadSurface]:
    """The cleat on a plane z = 0.015 + 0.01 x + 0.02 y: no edge is flat or at zero."""
    xs = -0.6 + RES * np.arange(NX)
    X, Y = np.meshgrid(xs, xs)
    z = (trapezoidal_cleat().height(X) + 0.015 + 0.01 * X + 0.02 * Y).ravel()
    msg = RoadSurface(
        origin_x=-0.6, origin_y=-0.6, resolution_x=RES, resolution_y=RES, size_x=NX, size_y=NY, z=z.tolist()
    )
    msg.header.frame_id = "road"
    return GridSurface(-0.6, -0.6, RES, RES, NX, NY, z), msg


def test_a_pose_off_the_grid_is_processed_flat_at_the_edge_with_a_warning(rig):
    """At (2.0, 0.3) m, 1.4 m beyond the grid's x edge: the road is the edge column held flat
    along x (z = 0.021 + 0.02 y there, not the plane extrapolated: 0.035 + ...), every output
    is the model's on that grid, and /diagnostics says WARN naming the off-area reason."""
    grid, msg = tilted_grid()
    rig.pub_surface.publish(msg)
    assert rig.spin(lambda: rig.node.health.profile_ok)
    edge = 0.015 + 0.01 * 0.6 + 0.02 * 0.3
    z = fixed_axle_height(3500, rig.node.params) + edge
    rig.pose(2.0, 0.3, z, (0.0, 0.0, 0.0, 1.0), 0)
    assert rig.spin(lambda: len(rig.out["force"]) == 1 and len(rig.out["plane"]) == 1 and len(rig.out["state"]) == 1)
    want = Model(rig.node.params, grid).simulate_poses(
        np.array([2.0]), np.array([0.3]), np.array([z]), 0.0, 0.0, np.ones(1)
    )
    pl = rig.out["plane"][0]
    for f in ("height", "slope", "banking", "deflection"):
        assert getattr(pl, f) == pytest.approx(float(getattr(want.plane, f)[0]), abs=1e-12), f
    assert rig.out["force"][0].wrench.force.z == pytest.approx(float(want.fz[0]), abs=1e-9)
    assert rig.out["state"][0].fz == pytest.approx(float(want.fz[0]), abs=1e-9)
    assert bool(want.off_profile[0])
    assert pl.height == pytest.approx(edge, abs=1e-4)  # the edge's height, held flat
    assert pl.banking == pytest.approx(math.atan(0.02), abs=1e-4) and abs(pl.slope) < 1e-6
    assert rig.out["force"][0].wrench.force.z == pytest.approx(3500.0, rel=0.05)
    s = rig.status(lambda s: "off the road's area (grid)" in s.message)
    assert s.level == DiagnosticStatus.WARN, s.message
    assert "flat at its edge heights" in s.message
    assert int(values_of(s)["off_profile"]) == 1 and int(values_of(s)["processed"]) == 1


def test_the_road_topics_and_the_contact_force_have_the_contracts_qos(rig):
    """Seen from another participant: road_surface and road_profile are reliable, transient
    local subscriptions, the outputs (contact_force too) reliable, volatile publishers.
    Depth and history are not carried by DDS discovery (a remote endpoint shows depth 0,
    history unknown), so those are read from the node's own endpoints: 1 and KEEP_LAST for
    the roads, 10 for the outputs and wheel_center."""
    with graph_probe(rig.client.context) as probe:
        me = [("/", "tire_enveloping")]
        outputs = ("/contact_force", "/vertical_force", "/enveloping_state", "/effective_road_plane")

        def discovered() -> bool:
            return (
                all(
                    endpoints(probe.get_subscriptions_info_by_topic(t)) == me
                    for t in ("/road_surface", "/road_profile")
                )
                and all(endpoints(probe.get_publishers_info_by_topic(t)) == me for t in outputs)
                and (
                    len(probe.get_subscriptions_info_by_topic("/wheel_center")) == 2  # the reader and the counter
                )
            )

        assert wait_for(discovered, 30.0)
        for t in ("/road_surface", "/road_profile"):
            (e,) = probe.get_subscriptions_info_by_topic(t)
            assert e.qos_profile.reliability == ReliabilityPolicy.RELIABLE, t
            assert e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL, t
        for t in outputs:
            (e,) = probe.get_publishers_info_by_topic(t)
            assert e.qos_profile.reliability == ReliabilityPolicy.RELIABLE, t
            assert e.qos_profile.durability == DurabilityPolicy.VOLATILE, t
        poses = probe.get_subscriptions_info_by_topic("/wheel_center")
        assert all(e.qos_profile.reliability == ReliabilityPolicy.RELIABLE for e in poses)
    subs = {s.topic_name: s.qos_profile for s in rig.node.subscriptions}
    for t in ("/road_surface", "/road_profile"):
        assert (subs[t].history, subs[t].depth) == (HistoryPolicy.KEEP_LAST, 1), t
        assert subs[t].durability == DurabilityPolicy.TRANSIENT_LOCAL, t
    assert (subs["/wheel_center"].history, subs["/wheel_center"].depth) == (HistoryPolicy.KEEP_LAST, 10)
    pubs = {p.topic_name: p.qos_profile for p in rig.node.publishers}
    for t in outputs:
        assert (pubs[t].history, pubs[t].depth, pubs[t].reliability) == (
            HistoryPolicy.KEEP_LAST,
            10,
            ReliabilityPolicy.RELIABLE,
        ), t


def test_a_strain_softening_variant_set_at_run_time_on_a_grid_is_rejected_and_nothing_changes(rig):
    """set_parameters softening.variant strain_rolling while the node runs on a RoadSurface: the
    strain variants need a longitudinal profile, so the change is refused with that reason
    (before: validated without the road, then half-applied: the node's parameters were the
    refused ones while the model kept the old), the parameters stay as they were and the next
    pose is answered as before the attempt."""
    grid, msg = cleat_grid(0.5)
    rig.pub_surface.publish(msg)
    assert rig.spin(lambda: rig.node.health.profile_ok)
    before = rig.node.params
    z = fixed_axle_height(3500, before)
    rig.pose(0.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 0)
    assert rig.spin(lambda: len(rig.out["state"]) == 1)
    res = rig.node.set_parameters_atomically(  # both or neither (set_parameters goes one by one)
        [Parameter("softening.variant", value="strain_rolling"), Parameter("cam.n_width", value=4)]
    )
    assert not res.successful
    assert "needs a longitudinal road profile" in res.reason and "3D surface" in res.reason, res.reason
    assert rig.node.params == before
    assert rig.node.get_parameter("softening.variant").value == before.softening.variant
    assert rig.node.get_parameter("cam.n_width").value == 10
    rig.pose(0.0, 0.0, z, (0.0, 0.0, 0.0, 1.0), 1)
    assert rig.spin(lambda: len(rig.out["state"]) == 2 and len(rig.out["plane"]) == 2)
    assert len(rig.out["plane"][1].row_heights) == 10
    # the same pose again on the same road and tyre: the same force (softening memory aside, the
    # first pose set it; compare with the model core run over both poses)
    want = Model(before, grid).stepper()
    for k in range(2):
        tick = want.step_pose(0.0, 0.0, z, 0.0, 0.0, 1.0 + k * 1e-3)
    assert rig.out["state"][1].fz == pytest.approx(tick.fz, abs=1e-9)
    assert rig.node.health.rejected_parameter_changes == 1
