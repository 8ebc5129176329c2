"""DDS helpers shared by the DDS tests: spinning until a condition holds, unique topic names, a
graph probe in a second Context.
(The isolated rclpy context on a random domain id is conftest.py's ``ctx`` fixture.)"""

from __future__ import annotations

import time
import uuid
from contextlib import contextmanager


DEADLINE_S = 10.0


def spin_until(executor, done, deadline_s=DEADLINE_S):
    end = time.monotonic() + deadline_s
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return done()


def unique_topic(base):
    return f"{base}_{uuid.uuid4().hex[:8]}"


def wait_for(done, deadline_s=DEADLINE_S):
    """Poll ``done()`` (no executor: the DDS graph is updated by rmw's own threads)."""
    end = time.monotonic() + deadline_s
    while not done() and time.monotonic() < end:
        time.sleep(0.05)
    return done()


@contextmanager
def graph_probe(context, name="graph_probe"):
    """A node in a second rclpy Context on ``context``'s domain: a separate DDS participant,
    so what it sees of the graph came over discovery, as for any other process."""
    import rclpy

    other = rclpy.Context()
    rclpy.init(context=other, domain_id=context.get_domain_id())
    node = rclpy.create_node(name, context=other)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=other)


def endpoints(infos):
    """(node namespace, node name) of each endpoint in a get_*_info_by_topic answer, sorted;
    names not yet known (the node's discovery info comes after its endpoints') as '?'."""
    return sorted(
        (
            "?" if e.node_namespace == "_NODE_NAMESPACE_UNKNOWN_" else e.node_namespace,
            "?" if e.node_name == "_NODE_NAME_UNKNOWN_" else e.node_name,
        )
        for e in infos
    )
