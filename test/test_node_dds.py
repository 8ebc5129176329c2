"""The node over real DDS: a Tire A cleat crossing gives exactly Model.simulate's numbers.

The node runs in this process (its own executor thread) on a random domain; the client
publishes the profile (transient local) and the poses in lockstep, matching each pose's
three outputs by stamp (tire_enveloping.ros.crossing).
"""
import signal
from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.model import Model, fixed_axle_height, load_params, trapezoidal_cleat
from tire_enveloping.ros import convert
from tire_enveloping.ros.crossing import CrossingClient, node_times, random_domain_id, run_crossing

pytestmark = pytest.mark.timeout(60)

ROOT = Path(__file__).resolve().parents[1]
TIRE_A = ROOT / "config" / "tire_a.yaml"
N_POSES = 200


def crossing_poses(params, n=N_POSES):
    """Tire A at the fixed axle height of 3500 N rolling over the 10 mm cleat at 0.25 m/s."""
    x = np.linspace(-0.25, 0.25, n)
    z = np.full(n, fixed_axle_height(3500.0, params))
    t = 100.0 + np.arange(n) * 0.008
    return x, z, t


def test_cleat_crossing_outputs_equal_model_simulate_with_pose_headers():
    params = load_params(TIRE_A)
    road = trapezoidal_cleat()
    x, z, t = crossing_poses(params)
    frame = "road"
    with CrossingClient(TIRE_A, domain_id=random_domain_id()) as c:
        c.publish_profile(road)
        c.sync(float(x[0]), float(z[0]), 0.0)
        res = c.cross(x, z, t, frame_id=frame)
        assert c.drain() == {"vertical_force": [], "enveloping_state": [], "effective_road_plane": []}

    sim = Model(params, road).simulate(x, z, node_times(t))
    assert len(res) == N_POSES
    # Stamps and frame ids are the poses' (cross() matched every output by stamp and frame).
    assert res.stamp_ns.tolist() == [convert.stamp_to_ns(convert.sec_to_stamp(v)) for v in t]
    assert res.frame_id == [frame] * N_POSES
    for f in convert.PLANE_FIELDS:
        np.testing.assert_allclose(res.plane[f], getattr(sim.plane, f), rtol=0, atol=1e-9, err_msg=f)
    for f in ("fz", "fz_symmetric", "stiffness", "cycle_count", "stiffness_scale"):
        np.testing.assert_allclose(res.state[f], getattr(sim, f), rtol=0, atol=1e-9, err_msg=f)
    # vertical_force: force.z is fz, every other component exactly 0.
    np.testing.assert_array_equal(res.wrench[:, 2], res.state["fz"])
    np.testing.assert_array_equal(np.delete(res.wrench, 2, axis=1), 0.0)
    # The crossing really is over the cleat: the force rises well above the flat-road value.
    assert res.fz.max() > res.fz[0] + 500.0


def test_outputs_copy_any_frame_id_and_stamp_of_the_pose():
    params = load_params(TIRE_A)
    x, z, t = crossing_poses(params, 3)
    with CrossingClient(params, domain_id=random_domain_id()) as c:
        c.publish_profile(trapezoidal_cleat())
        c.sync(float(x[0]), float(z[0]))
        for i, frame in enumerate(("road", "rig/road", "")):
            stamp = convert.sec_to_stamp(t[i])
            out = c.send(float(x[i]), float(z[i]), stamp, frame_id=frame)
            for m in (out.force, out.state, out.plane):
                assert m.header.frame_id == frame
                assert (m.header.stamp.sec, m.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)


def test_run_crossing_with_the_node_as_a_subprocess():
    """The console script over loopback DDS gives the same numbers as in-process."""
    params = load_params(TIRE_A)
    road = trapezoidal_cleat()
    x, z, t = crossing_poses(params, 40)
    res = run_crossing(TIRE_A, road, x, z, t, mode="subprocess", domain_id=random_domain_id())
    sim = Model(params, road).simulate(x, z, node_times(t))
    np.testing.assert_allclose(res.fz, sim.fz, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.deflection, sim.plane.deflection, rtol=0, atol=1e-9)
    assert np.all(res.latency_force > 0) and np.all(res.latency >= res.latency_force)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_node_process_exits_cleanly_on_ctrl_c_and_sigterm(sig):
    with CrossingClient(TIRE_A, mode="subprocess", domain_id=random_domain_id()) as c:
        c.proc.send_signal(sig)            # the client saw the node up: it is spinning
        assert c.proc.wait(timeout=10) == 0
        assert "Traceback" not in c.stderr()
