"""The node's own settings: its read-only keys, the road keys, QoS profiles, start-up checks.

``qos.*``, ``node.*`` and ``road.*`` are declared by :class:`~tire_enveloping.ros.node.EnvelopingNode`
from these infos; the vehicle host (``vehicle.py``) reads the same. The QoS profiles are the
contract's ("Node topics").
"""

from __future__ import annotations

from typing import Any, Mapping

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..model.paramspec import ParameterError, ParamInfo, Spec, coerce
from . import convert
from .roads import BORDER_MODES

# Parameters rclpy itself declares on every node; they are neither ours nor typos.
RCLPY_KEYS = frozenset({"use_sim_time", "start_type_description_service"})

# The node's own parameters (read-only, fixed at start).
NODE_INFOS: tuple[ParamInfo, ...] = (
    ParamInfo(
        "qos.wheel_center",
        str,
        "reliable",
        Spec("-", "reliability of the wheel_center subscription", choices=("reliable", "best_effort")),
    ),
    ParamInfo(
        "qos.wheel_center_depth",
        int,
        10,
        Spec("-", "depth of the wheel_center subscription: the bound of the input queue", lo=1, hi=1000),
    ),
    ParamInfo(
        "node.diagnostics_period",
        float,
        1.0,
        Spec("s", "period of the /diagnostics report (steady clock)", lo=0.01, hi=3600.0),
    ),
    ParamInfo(
        "node.warn_throttle",
        float,
        5.0,
        Spec("s", "minimum interval between repeated warnings of one kind", lo=0.0, hi=3600.0),
    ),
    ParamInfo(
        "node.executor",
        str,
        "events",
        Spec(
            "-",
            "executor used by main(): events (rclpy's C++ EventsExecutor) or single_threaded",
            choices=("events", "single_threaded"),
        ),
    ),
)
# The road source from a file (settable at run time: validated on set, previous road kept on failure).
ROAD_INFOS: tuple[ParamInfo, ...] = (
    ParamInfo(
        "road.crg_file",
        str,
        "",
        Spec(
            "-", "OpenCRG road file (path; empty = none): loaded at start or when set, replacing any other road source"
        ),
    ),
    ParamInfo(
        "road.crg_border_mode_u",
        str,
        "",
        Spec("-", "OpenCRG border mode along u ('' = the file's)", choices=BORDER_MODES),
    ),
    ParamInfo(
        "road.crg_border_mode_v",
        str,
        "",
        Spec("-", "OpenCRG border mode along v ('' = the file's)", choices=BORDER_MODES),
    ),
)
NODE_KEYS = frozenset(i.key for i in NODE_INFOS + ROAD_INFOS)
ROAD_KEYS = frozenset(i.key for i in ROAD_INFOS)

COUNTER_DEPTH = 2000  # the arrival counter's history: deeper than any allowed queue (<= 1000)

ROAD_PROFILE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def reliable_qos(depth: int) -> QoSProfile:
    """Reliable, keep the last ``depth``, volatile: the contract's output topics (depth 10) and
    the clients' readers of them, the wheel_center default."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


OUTPUT_QOS = reliable_qos(10)
DIAGNOSTICS_QOS = QoSProfile(depth=10)


def wheel_center_qos(reliability: str = "reliable", depth: int = 10) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE),
        durability=DurabilityPolicy.VOLATILE,
    )


class StartupError(ParameterError):
    """The node cannot start with the parameters it was given; the message names the key."""


def received_overrides(node: Node) -> dict[str, Any]:
    """The parameter overrides rclpy handed the node (params files, ``-p``, constructor).

    rclpy 7.1 (Jazzy) keeps them in ``Node._parameter_overrides`` (name -> Parameter) and has
    no public getter; that dict is what ``declare_parameter`` reads, so it is the truth.
    """
    raw = getattr(node, "_parameter_overrides", None)
    if raw is None:  # pragma: no cover - a future rclpy renaming it
        raise StartupError(
            "this rclpy does not expose the node's parameter overrides "
            "(Node._parameter_overrides); cannot validate the parameter file"
        )
    return {name: convert.python_value(p.value) for name, p in raw.items()}


def validate_node_keys(flat: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Values of the node's own keys (defaults filled in); unknown qos./node. keys raise."""
    for key in flat:
        if key.startswith(("qos.", "node.", "road.")) and key not in NODE_KEYS:
            raise ParameterError(f"{source}: unknown parameter '{key}' (node keys: {', '.join(sorted(NODE_KEYS))})")
    return {i.key: coerce(i, flat[i.key], source) if i.key in flat else i.default for i in NODE_INFOS + ROAD_INFOS}
