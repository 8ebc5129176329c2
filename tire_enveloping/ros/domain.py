"""ROS_DOMAIN_ID for runs that must not hear each other on one machine (tests, closed loops)."""

from __future__ import annotations

import random

DOMAIN_IDS = (1, 200)  # the range drawn from: clear of 0, the default domain


def random_domain_id() -> int:
    """A domain id drawn uniformly from DOMAIN_IDS (inclusive)."""
    return random.randint(*DOMAIN_IDS)
