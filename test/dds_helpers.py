"""DDS helpers shared by the DDS tests: spinning until a condition holds, unique topic names.
(The isolated rclpy context on a random domain id is conftest.py's ``ctx`` fixture.)"""

from __future__ import annotations

import time
import uuid


DEADLINE_S = 10.0


def spin_until(executor, done, deadline_s=DEADLINE_S):
    end = time.monotonic() + deadline_s
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return done()


def unique_topic(base):
    return f"{base}_{uuid.uuid4().hex[:8]}"
