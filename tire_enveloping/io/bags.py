"""The bag layer's public names under their old module name, for callers written before the split.

New code imports from :mod:`tire_enveloping.io` (the package re-exports everything here). The
layer itself: :mod:`.names` (topics, types, field order), :mod:`.codec` (CDR),
:mod:`.msgtypes` (rosbags typestores), :mod:`.columns` (n messages from numpy columns),
:mod:`.mcap_sink` / :mod:`.mcap_scan` (MCAP framing with the ``mcap`` package's record
classes), :mod:`.writer` (:class:`BagWriter`, atomic or streaming), :mod:`.reader`
(:func:`open_bag`, :class:`Bag`), :mod:`.runs` (:class:`Run`, :func:`read_run`,
:func:`write_run`).
"""

from __future__ import annotations

from . import *  # noqa: F403 - the package's public names
from . import __all__  # noqa: F401
