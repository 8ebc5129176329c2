"""DDS helpers shared by the message and CDR tests: an isolated rclpy context on a random
domain id, spinning until a condition holds, unique topic names."""
from __future__ import annotations

import time
import uuid

import pytest
import rclpy

from tire_enveloping.ros.domain import random_domain_id

DEADLINE_S = 10.0


@pytest.fixture
def ctx():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=random_domain_id())
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def spin_until(executor, done, deadline_s=DEADLINE_S):
    end = time.monotonic() + deadline_s
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return done()


def unique_topic(base):
    return f"{base}_{uuid.uuid4().hex[:8]}"
