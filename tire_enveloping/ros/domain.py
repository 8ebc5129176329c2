"""ROS_DOMAIN_ID for runs that must not hear each other on one machine (tests, closed loops)."""

from __future__ import annotations

import random

# The range drawn from: clear of 0 (the default domain) and no higher than 101, the highest id
# whose DDS ports (7400 + 250 id + offsets) stay below Linux's ephemeral range (32768-60999);
# above it a participant's port can collide with a socket the kernel handed out, and discovery
# silently fails (ROS 2 docs, "About Domain ID").
DOMAIN_IDS = (1, 101)

_deck: list[int] = []


def random_domain_id() -> int:
    """A domain id from DOMAIN_IDS (inclusive), drawn without replacement in this process.

    Consecutive runs in one process (a test session) never share a domain until every id has
    been used once, so a run never hears a node a previous run left shutting down.
    """
    if not _deck:
        _deck.extend(range(DOMAIN_IDS[0], DOMAIN_IDS[1] + 1))
        random.shuffle(_deck)
    return _deck.pop()
