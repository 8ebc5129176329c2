"""What a crossing through the node returns (crossing.py): the outputs of one pose, a whole
crossing's arrays, a free-running stream's, the client's errors, the node's time stamps."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState

from ..model.params import ModelParams, dump_params
from ..ros import convert

__all__ = [
    "CrossingError",
    "CrossingResult",
    "NodeExited",
    "Outputs",
    "StreamResult",
    "node_times",
    "params_yaml",
    "stamps_of",
]


class CrossingError(RuntimeError):
    """Something the crossing waited for did not happen; the message says what."""


class NodeExited(CrossingError):
    """The node subprocess ended; ``returncode`` and ``stderr`` tell why."""

    def __init__(self, returncode: int, stderr: str) -> None:
        last = next((ln for ln in reversed(stderr.strip().splitlines()) if ln.strip()), "")
        super().__init__(f"tire_enveloping_node exited with status {returncode}: {last}")
        self.returncode = returncode
        self.stderr = stderr


@dataclass
class Outputs:
    """The four outputs of one pose and the latencies [s] from publishing the pose."""

    force: WrenchStamped
    state: EnvelopingState
    plane: EffectiveRoadPlane
    latency_force: float
    latency: float  # to the last of the four
    contact: WrenchStamped | None = None


@dataclass
class CrossingResult:
    """Every published field per pose (arrays in pose order) and per-pose latency [s]."""

    stamp_ns: np.ndarray
    t: np.ndarray  # the stamps as the node's float seconds
    frame_id: list[str]
    plane: dict[str, np.ndarray]  # EffectiveRoadPlane scalar fields (+ row_heights: objects)
    state: dict[str, np.ndarray]  # EnvelopingState fields
    wrench: np.ndarray  # (n, 6): force x y z, torque x y z
    latency_force: np.ndarray  # pose published -> vertical_force received [s]
    latency: np.ndarray  # pose published -> last of the four received [s]
    contact: np.ndarray | None = None  # (n, 6): contact_force's force x y z, torque x y z

    def __getattr__(self, name: str) -> np.ndarray:
        for d in ("plane", "state"):
            values = self.__dict__.get(d, {})
            if name in values:
                return values[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return int(self.stamp_ns.size)


@dataclass
class StreamResult:
    """An open-loop run: per-pose latency [s] per output topic (NaN: never arrived)."""

    n: int
    duration: float  # first to last publish [s]
    latency_force: np.ndarray
    latency: dict[str, np.ndarray]

    @property
    def dropped(self) -> int:
        """Poses for which at least one of the outputs never arrived."""
        missing = np.zeros(self.n, dtype=bool)
        for v in self.latency.values():
            missing |= np.isnan(v)
        return int(missing.sum())


def stamps_of(t: Iterable[float]) -> list[Time]:
    return [convert.sec_to_stamp(v) for v in t]


def node_times(t: Iterable[float]) -> np.ndarray:
    """The float times the node will see for poses stamped from ``t`` (stamp round trip)."""
    return np.array([convert.stamp_to_sec(s) for s in stamps_of(t)])


def params_yaml(params: ModelParams | Mapping[str, Any], extra: Mapping[str, Any] | None) -> str:
    if isinstance(params, ModelParams):
        return dump_params(params, extra=extra)
    flat = dict(params)
    flat.update(extra or {})
    return yaml.safe_dump({"/**": {"ros__parameters": flat}}, sort_keys=False)
