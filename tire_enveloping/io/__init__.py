"""Bag input/output without ROS: measurement and replay bags (rosbag2 directory or bare MCAP);
OpenCRG road files.

See :mod:`tire_enveloping.io.bags` for the formats, the pairing policy and truncation handling,
:mod:`tire_enveloping.io.crg` for OpenCRG roads (read) and :mod:`tire_enveloping.io.crg_write`
(test roads, written).
"""
from .bags import (
    CONTACT_FORCE,
    EFFECTIVE_ROAD_PLANE,
    EFFECTIVE_ROAD_PLANE_TYPE,
    ENVELOPING_STATE,
    ENVELOPING_STATE_TYPE,
    MEASURED_FORCE,
    PAIRING_TOLERANCE_NS,
    POSE_STAMPED,
    ROAD_PROFILE,
    ROAD_PROFILE_TYPE,
    ROAD_SURFACE,
    ROAD_SURFACE_TYPE,
    VERTICAL_FORCE,
    WHEEL_CENTER,
    WRENCH_STAMPED,
    Bag,
    BagWriter,
    ProfileSample,
    Run,
    TopicInfo,
    message_definitions,
    open_bag,
    pack_cdr,
    pose_columns,
    profile_message,
    read_run,
    seconds_to_ns,
    typestore,
    write_run,
)
from .crg import CrgSurface, load_crg
from .crg_write import write_banked_crg, write_crg, write_profile_crg
from .errors import BagError, BagWarning, CrgError

__all__ = [
    'CONTACT_FORCE', 'ROAD_SURFACE', 'ROAD_SURFACE_TYPE', 'pose_columns', 'EFFECTIVE_ROAD_PLANE', 'EFFECTIVE_ROAD_PLANE_TYPE', 'ENVELOPING_STATE', 'ENVELOPING_STATE_TYPE',
    'MEASURED_FORCE', 'PAIRING_TOLERANCE_NS', 'POSE_STAMPED', 'ROAD_PROFILE', 'ROAD_PROFILE_TYPE',
    'VERTICAL_FORCE', 'WHEEL_CENTER', 'WRENCH_STAMPED', 'Bag', 'BagError', 'BagWarning', 'BagWriter',
    'CrgError', 'CrgSurface', 'load_crg', 'write_banked_crg', 'write_crg', 'write_profile_crg',
    'ProfileSample', 'Run', 'TopicInfo', 'message_definitions', 'open_bag', 'pack_cdr', 'profile_message', 'read_run',
    'seconds_to_ns', 'typestore', 'write_run',
]
