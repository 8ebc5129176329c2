"""The node composed into the simulator's process (one rclpy Context, ``process_pending``).

A simulator that hosts the node calls ``EnvelopingNode.process_pending()`` right after it
publishes a pose; delivery inside one Context happens in ``publish()``, so the three answers
are in the simulator's readers when the call returns. Pinned here: the composed loop gives
the same run as node and peer in two processes (bit for bit in lockstep), free running at
1 kHz never has a late or lost answer (however loaded the machine: the answers are in the
readers when ``process_pending`` returns; the pace reached is bench_soak.py's), the composed
node's pose reader is served only by ``process_pending`` (no executor event piles up per
pose), and a bad tyre YAML is a clear error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile

from tire_enveloping.io import open_bag
from tire_enveloping.model import fixed_axle_height, load_params
from tire_enveloping.io.codec import encode_pose_stamped
from tire_enveloping.sim.closed_loop import run_closed_loop

from dds_helpers import spin_until

pytestmark = pytest.mark.dds

ROOT = Path(__file__).resolve().parents[1]
TIRE_A = ROOT / "config" / "tire_a.yaml"
RING_A = ROOT / "config" / "rigid_ring_tire_a.yaml"
OUTPUTS = ("/effective_road_plane", "/enveloping_state", "/vertical_force")


@pytest.mark.slow
def test_composed_lockstep_equals_two_processes(tmp_path):
    h = fixed_axle_height(3500.0, load_params(TIRE_A))
    kw = dict(axle_height=h, quiet=True, final_diagnostics=False)
    two = run_closed_loop(tmp_path, TIRE_A, RING_A, 30.0, bag_name="two.mcap", **kw)
    one = run_closed_loop(tmp_path, TIRE_A, RING_A, 30.0, bag_name="one.mcap", composed=True, **kw)
    assert len(one.t) == len(two.t) > 500
    np.testing.assert_array_equal(one.fz, two.fz)
    np.testing.assert_array_equal(one.z_ring, two.z_ring)
    np.testing.assert_array_equal(one.slope, two.slope)
    assert one.fz.max() > one.fz[0] + 500.0  # the cleat is in it
    # the same bag: every pose and its three answers
    bag = open_bag(one.bag, strict=True)
    n = len(one.t)
    for topic in ("/wheel_center", *OUTPUTS, "/rim_center", "/axle_force"):
        assert bag.topics[topic].count == n, topic


@pytest.mark.slow
def test_composed_free_running_1khz_has_no_late_or_lost_answer(tmp_path):
    r = run_closed_loop(
        tmp_path,
        TIRE_A,
        RING_A,
        3.6,
        mode="free_running",
        duration=2.0,
        rate_hz=1000.0,
        quiet=True,
        bag_name="free.mcap",
        composed=True,
        final_diagnostics=False,
    )
    n = len(r.t)
    assert n == 2001
    assert r.late_count == 0 and r.lost_count == 0
    assert np.isfinite(r.latency).all()  # every answer came, and its time was taken
    assert np.isfinite(r.start_lag).all() and r.stats.behind == int(np.sum(r.start_lag > 1e-3))
    # The pace reached and the latency depend on the machine's load: benchmarks/bench_soak.py
    # measures them (its "pace reached" and latency rows), not this test.


def _node(ctx, **kw):
    from tire_enveloping.ros.node import EnvelopingNode

    return EnvelopingNode(context=ctx, cli_args=["--ros-args", "--params-file", str(TIRE_A)], **kw)


def test_composed_node_is_served_only_by_process_pending(ctx):
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from tire_enveloping.model import trapezoidal_cleat
    from tire_enveloping.ros import convert
    from tire_enveloping.ros.node import ROAD_PROFILE_QOS, make_executor
    from tire_enveloping_msgs.msg import RoadProfile

    node = _node(ctx, poses_by_executor=False)
    host = rclpy.create_node("host", context=ctx)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    ex.add_node(host)
    got = []
    host.create_subscription(WrenchStamped, "vertical_force", got.append, QoSProfile(depth=100))
    pub_road = host.create_publisher(RoadProfile, "road_profile", ROAD_PROFILE_QOS)
    pub_pose = host.create_publisher(PoseStamped, "wheel_center", QoSProfile(depth=10))
    pub_road.publish(convert.profile_to_msg(trapezoidal_cleat()))
    assert spin_until(ex, lambda: node._stepper is not None, 5.0)
    # the pose reader is not among the node's executor-visible subscriptions
    assert all(s.topic_name != "/wheel_center" for s in node.subscriptions)
    for k in range(5):
        pub_pose.publish(encode_pose_stamped(1, k * 1000, "road", -0.3 + 1e-3 * k, 0.0, 0.27))
    assert not spin_until(ex, lambda: bool(got), 0.3)  # spinning does not handle the poses
    assert node.process_pending() == 5  # they were waiting, all five
    assert node.process_pending() == 0
    assert spin_until(ex, lambda: len(got) >= 5, 2.0)
    assert [m.header.stamp.nanosec for m in got] == [k * 1000 for k in range(5)]
    assert all(m.wrench.force.z > 1000.0 for m in got)
    ex.shutdown(timeout_sec=1.0)
    node.destroy_node()
    assert node.process_pending() == 0  # destroyed: nothing to take, no crash
    host.destroy_node()


def test_composed_loop_with_a_bad_tyre_yaml_names_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TIRE_A.read_text().replace("tire.unloaded_radius", "tire.unloaded_radios", 1))
    with pytest.raises(ValueError, match="unloaded_radios"):
        run_closed_loop(tmp_path, bad, RING_A, 20.0, quiet=True, composed=True)
    assert not (tmp_path / "closed_loop_bad_lockstep_rig_20kmh.mcap").exists()


@pytest.mark.parametrize("node_args, depth", [(None, 100), (["-p", "qos.wheel_center_depth:=7"], 7)])
def test_free_running_loop_starts_the_node_with_a_deep_queue_unless_told(tmp_path, node_args, depth):
    seen = []
    r = run_closed_loop(
        tmp_path,
        TIRE_A,
        RING_A,
        3.6,
        mode="free_running",
        duration=0.05,
        rate_hz=250.0,
        quiet=True,
        composed=True,
        final_diagnostics=False,
        node_args=node_args,
        hooks={3: lambda peer, k: seen.append(peer.node_parameters(["qos.wheel_center_depth"]))},
    )
    assert seen == [{"qos.wheel_center_depth": depth}]
    assert r.lost_count == 0
