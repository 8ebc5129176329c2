"""Bag input/output without ROS: measurement and replay bags (rosbag2 directory or bare MCAP);
OpenCRG road files.

Modules: :mod:`.names` (the contract's topics, types and message field order), :mod:`.codec`
(the one CDR codec: single messages for the node and the peer, column layouts for bags),
:mod:`.msgtypes` (rosbags typestores: the project's types, a bag's own), :mod:`.columns`
(n messages packed from numpy columns), :mod:`.mcap_sink` and :mod:`.mcap_scan` (MCAP framing
through the ``mcap`` package's record classes, payloads vectorised), :mod:`.writer`
(:class:`BagWriter`: atomic, or streaming for recordings), :mod:`.reader` (:func:`open_bag`,
:class:`Bag`: truncated bags read to the cut), :mod:`.runs` (:class:`Run`, :func:`read_run`,
:func:`write_run`, the pairing policy); :mod:`.crg` for OpenCRG roads (read) and
:mod:`.crg_write` (test roads, written). Nothing here imports ROS.
"""

from .columns import pack_cdr
from .crg import CrgSurface, load_crg
from .crg_write import write_banked_crg, write_crg, write_profile_crg
from .errors import BagError, BagWarning, CrgError
from .msgtypes import message_definitions, typestore
from .names import (
    CONTACT_FORCE,
    EFFECTIVE_ROAD_PLANE,
    EFFECTIVE_ROAD_PLANE_TYPE,
    ENVELOPING_STATE,
    ENVELOPING_STATE_TYPE,
    MEASURED_FORCE,
    POSE_STAMPED,
    ROAD_PROFILE,
    ROAD_PROFILE_TYPE,
    ROAD_SURFACE,
    ROAD_SURFACE_TYPE,
    VERTICAL_FORCE,
    WHEEL_CENTER,
    WRENCH_STAMPED,
)
from .reader import Bag, TopicInfo, open_bag
from .run_write import pose_columns, profile_message, surface_message, write_run
from .runs import PAIRING_TOLERANCE_NS, ProfileSample, Run, SurfaceSample, read_run, seconds_to_ns
from .writer import BagWriter

__all__ = [
    'CONTACT_FORCE',
    'EFFECTIVE_ROAD_PLANE',
    'EFFECTIVE_ROAD_PLANE_TYPE',
    'ENVELOPING_STATE',
    'ENVELOPING_STATE_TYPE',
    'MEASURED_FORCE',
    'PAIRING_TOLERANCE_NS',
    'POSE_STAMPED',
    'ROAD_PROFILE',
    'ROAD_PROFILE_TYPE',
    'ROAD_SURFACE',
    'ROAD_SURFACE_TYPE',
    'VERTICAL_FORCE',
    'WHEEL_CENTER',
    'WRENCH_STAMPED',
    'Bag',
    'BagError',
    'BagWarning',
    'BagWriter',
    'CrgError',
    'CrgSurface',
    'ProfileSample',
    'Run',
    'SurfaceSample',
    'TopicInfo',
    'load_crg',
    'message_definitions',
    'open_bag',
    'pack_cdr',
    'pose_columns',
    'profile_message',
    'read_run',
    'seconds_to_ns',
    'surface_message',
    'typestore',
    'write_banked_crg',
    'write_crg',
    'write_profile_crg',
    'write_run',
]
