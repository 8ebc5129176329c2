"""The node's repeated warnings: one line per kind per ``node.warn_throttle``, however many
poses trigger it, kept by the node itself (rclpy's own ``throttle_duration_sec`` inspects the
caller's frame on every call: 0.6 ms per suppressed warning, on every tick of a pose stream
off the road, more than the model's tick), on a profile, a grid and an OpenCRG road alike.
Poses are handed to the node's callback directly (its wheel_center reader unused), the log
lines read from the process' stderr.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tire_enveloping.io.codec import encode_pose_stamped
from tire_enveloping.model import fixed_axle_height, load_params, trapezoidal_cleat
import tire_enveloping.ros.node as node_module
from tire_enveloping.ros import convert
from tire_enveloping.ros.node import EnvelopingNode

from test_node_3d import cleat_grid

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]

ROOT = Path(__file__).resolve().parents[1]
TIRE_A = ROOT / "config" / "tire_a.yaml"
Z = fixed_axle_height(3500.0, load_params(TIRE_A))
OFF = "beyond the road profile"


CRG = ROOT / "data" / "opencrg" / "crg-txt" / "handmade_straight.crg"


def _node(ctx, throttle: float, *params: str) -> EnvelopingNode:
    args = ["--ros-args", "--params-file", str(TIRE_A), "-p", f"node.warn_throttle:={throttle}"]
    for p in params:
        args += ["-p", p]
    return EnvelopingNode(context=ctx, cli_args=args)


def _poses(node: EnvelopingNode, x: float, n: int, t0: float, y: float = 0.0, tick=None) -> None:
    for i in range(n):
        t = t0 + 1e-3 * i
        sec = int(t)
        if tick is not None:
            tick()
        node._on_pose(encode_pose_stamped(sec, int(round((t - sec) * 1e9)), "road", x, y, Z))


def test_a_pose_stream_off_the_road_warns_once_per_throttle_interval_and_every_pose_is_answered(ctx, capfd):
    node = _node(ctx, 3600.0)
    try:
        _poses(node, 0.0, 5, 10.0)  # before any road: dropped, one warning of that kind
        node._on_profile(convert.profile_to_msg(trapezoidal_cleat(0.01, 0.05, 45.0, 0.0, -0.6, 0.6)))
        _poses(node, 0.9, 300, 20.0)  # all beyond the profile's end
        h = node.health
    finally:
        node.destroy_node()
    err = capfd.readouterr().err
    assert err.count(OFF) == 1, err
    assert err.count("no road yet") == 1, err
    assert h.processed == 300 and h.off_profile == 300 and h.dropped_poses == 5


def test_the_warning_comes_again_once_the_throttle_interval_has_passed(ctx, capfd):
    node = _node(ctx, 0.2)
    try:
        node._on_profile(convert.profile_to_msg(trapezoidal_cleat(0.01, 0.05, 45.0, 0.0, -0.6, 0.6)))
        _poses(node, 0.9, 50, 20.0)
        time.sleep(0.3)
        _poses(node, 0.9, 50, 30.0)
    finally:
        node.destroy_node()
    assert capfd.readouterr().err.count(OFF) == 2


@pytest.mark.parametrize(
    "road, params, x, y, text",
    [
        ("grid", (), 2.0, 0.3, "m off the road_surface grid: flat at its edge heights"),
        ("crg", (f"road.crg_file:={CRG}", "road.crg_border_mode_u:=repeat"), 25.0, 0.0, "off the OpenCRG road's area"),
    ],
    ids=["grid", "crg"],
)
def test_an_off_area_stream_on_a_grid_or_crg_warns_once_per_throttle_interval_and_every_pose_is_answered(
    ctx, capfd, monkeypatch, road, params, x, y, text
):
    """1000 poses off the road's area, 7 ms apart on the node's (here: a test's) steady clock,
    node.warn_throttle 5 s: two log lines (at 0 s and at the first pose 5 s later), every
    pose processed and counted off the area."""
    clock = [1000.0]
    monkeypatch.setattr(node_module, "monotonic", lambda: clock[0])

    def tick() -> None:
        clock[0] += 0.007

    node = _node(ctx, 5.0, *params)
    try:
        if road == "grid":
            node._on_surface(cleat_grid()[1])
        assert node.health.road_source == road
        _poses(node, x, 1000, 20.0, y, tick)
        h = node.health
    finally:
        node.destroy_node()
    err = capfd.readouterr().err
    assert err.count(text) == 2, err
    assert h.processed == 1000 and h.off_profile == 1000
    assert h.rejected_poses == 0 and h.dropped_poses == 0
