"""``tire_enveloping_vehicle``: several wheel nodes in one process, one shared road.

    tire_enveloping_vehicle --ros-args --params-file config/vehicle_example.yaml

The host node (``tire_enveloping_vehicle``) reads its parameter file:

* ``vehicle.wheels``: the wheel names, e.g. ``[front_left, front_right, rear_left, rear_right]``;
* per wheel ``vehicle.<name>.params_file`` (the tyre YAML, required), ``vehicle.<name>.namespace``
  (default ``/<name>``), ``vehicle.<name>.n_width`` and ``vehicle.<name>.width`` (override
  ``cam.n_width`` / ``tire.width``; 0 = as the tyre file says);
* the road, shared by every wheel: ``road.crg_file`` (+ ``road.crg_border_mode_u``/``_v``), or
  the host's own ``road_surface`` / ``road_profile`` subscriptions (one each, whoever publishes
  last wins);
* ``qos.*`` and ``node.*``: as the node's, applied to every wheel.

Relative paths are taken from the parameter file's folder (then the working directory).
Each wheel is an :class:`~tire_enveloping.ros.node.EnvelopingNode` under its namespace
(``/front_left/wheel_center`` in, ``/front_left/contact_force`` out, ``/front_left/reset``, ...)
that reads no road itself: the host loads the road once and hands the same object to every
wheel, so one OpenCRG load and one grid serve them all. All nodes share one executor thread.
Bad parameters (a missing tyre file, an unknown key, a road that does not load, a wheel name
or namespace rclpy would refuse) stop the host at start with one line naming the key and exit
status 2.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name

from tire_enveloping_msgs.msg import RoadProfile as RoadProfileMsg
from tire_enveloping_msgs.msg import RoadSurface as RoadSurfaceMsg

from ..model.params import ModelParams, check_unknown_prefixes, read_parameter_file
from ..model.paramspec import ParameterError
from ..model.simulate import Model
from .node import (
    NODE_INFOS,
    RCLPY_KEYS,
    ROAD_PROFILE_QOS,
    EnvelopingNode,
    StartupError,
    received_overrides,
    run_process,
    validate_node_keys,
)
from .roads import Road, RoadRejected, from_crg_file, from_profile_msg, from_surface_msg

HOST_NAME = "tire_enveloping_vehicle"
PROG = "tire_enveloping_vehicle"
WHEEL_KEYS = ("params_file", "namespace", "n_width", "width")


@dataclass(frozen=True)
class WheelSpec:
    name: str
    namespace: str
    params_file: Path
    overrides: dict[str, Any]  # the wheel node's parameters (tyre file + host's node keys)


def _resolve(path: str, base: Path | None) -> Path:
    p = Path(path).expanduser()
    if p.is_absolute() or base is None or not (base / p).exists():
        return p
    return base / p


def _name_error(validate: Any, name: str) -> str:
    """'' when rclpy's ``validate`` accepts ``name``, else the rule it breaks (its first line)."""
    try:
        validate(name)
    except NameValidationException as e:
        return str(e).splitlines()[0].split(": ", 1)[-1].rstrip(":")
    return ""


def wheel_specs(flat: dict[str, Any], base: Path | None) -> tuple[list[WheelSpec], dict[str, Any]]:
    """The wheels and the host's node/road keys from the host's parameters; raises StartupError
    naming the key at fault."""
    names = flat.get("vehicle.wheels")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise StartupError(f"parameters: 'vehicle.wheels' must be a non-empty list of wheel names (got {names!r})")
    if len(set(names)) != len(names):
        raise StartupError(f"parameters: 'vehicle.wheels' names a wheel twice: {names}")
    for name in names:  # each is a wheel node's name: rclpy's rules, one line instead of its traceback
        why = _name_error(validate_node_name, name)
        if why:
            raise StartupError(f"parameters: 'vehicle.wheels' entry {name!r} is not a valid node name ({why})")
    for key in flat:
        if key.startswith("vehicle.") and key != "vehicle.wheels":
            _, wheel, *rest = key.split(".")
            if wheel not in names or len(rest) != 1 or rest[0] not in WHEEL_KEYS:
                raise StartupError(
                    f"parameters: unknown parameter '{key}' (per wheel: "
                    f"vehicle.<name>.{{{', '.join(WHEEL_KEYS)}}}; wheels: {', '.join(names)})"
                )
        elif not key.startswith(("vehicle.", "qos.", "node.", "road.")):
            raise StartupError(
                f"parameters: unknown parameter '{key}' (the host takes vehicle.*, road.*, qos.*, node.*)"
            )
    try:
        own = validate_node_keys({k: v for k, v in flat.items() if not k.startswith("vehicle.")}, "parameters")
    except ParameterError as e:
        raise StartupError(str(e)) from None
    node_keys = {i.key: own[i.key] for i in NODE_INFOS}
    specs = []
    for name in names:
        key = f"vehicle.{name}.params_file"
        if not isinstance(flat.get(key), str) or not flat[key]:
            raise StartupError(f"parameters: missing required parameter '{key}' (the wheel's tyre YAML)")
        path = _resolve(flat[key], base)
        try:
            tyre = read_parameter_file(path)
            check_unknown_prefixes(tyre, str(path))
        except ParameterError as e:
            raise StartupError(f"{key}: {e}") from None
        over = dict(tyre)
        for k, target in (("n_width", "cam.n_width"), ("width", "tire.width")):
            v = flat.get(f"vehicle.{name}.{k}", 0)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise StartupError(f"parameters: 'vehicle.{name}.{k}' must be a number, got {v!r}")
            if v:
                over[target] = int(v) if k == "n_width" else float(v)
        over.update(node_keys)
        try:
            ModelParams.from_flat(over, f"wheel {name} ({path})")
        except ParameterError as e:
            raise StartupError(str(e)) from None
        ns = flat.get(f"vehicle.{name}.namespace", f"/{name}")
        if not isinstance(ns, str) or not ns.startswith("/"):
            raise StartupError(f"parameters: 'vehicle.{name}.namespace' must be an absolute namespace, got {ns!r}")
        why = _name_error(validate_namespace, ns)
        if why:
            raise StartupError(f"parameters: 'vehicle.{name}.namespace' is not a valid namespace ({why}), got {ns!r}")
        specs.append(WheelSpec(name, ns, path, over))
    return specs, own


def _params_base(argv: list[str]) -> Path | None:
    for flag, path in zip(argv, argv[1:]):
        if flag == "--params-file":
            return Path(path).resolve().parent
    return None


class VehicleHost(Node):
    """The wheels of one vehicle in one process, sharing one road (module doc)."""

    def __init__(
        self,
        *,
        context: rclpy.context.Context | None = None,
        cli_args: list[str] | None = None,
        base: Path | None = None,
        poses_by_executor: bool = True,
    ) -> None:
        super().__init__(HOST_NAME, context=context, cli_args=cli_args)
        self.wheels: list[EnvelopingNode] = []
        try:
            flat = {k: v for k, v in received_overrides(self).items() if k not in RCLPY_KEYS}
            specs, own = wheel_specs(flat, base)
            self.settings = own
            for spec in specs:
                self.wheels.append(
                    EnvelopingNode(
                        spec.name,
                        namespace=spec.namespace,
                        context=self.context,
                        use_global_arguments=False,
                        parameter_overrides=[Parameter(k, value=v) for k, v in spec.overrides.items()],
                        shared_road=True,
                        poses_by_executor=poses_by_executor,
                    )
                )
            self.road: Road | None = None
            if own["road.crg_file"]:
                try:
                    road = from_crg_file(
                        str(_resolve(own["road.crg_file"], base)),
                        border_mode_u=own["road.crg_border_mode_u"],
                        border_mode_v=own["road.crg_border_mode_v"],
                    )
                except RoadRejected as e:
                    raise StartupError(f"road.crg_file: {e}") from None
                why = self._check(road)
                if why:
                    raise StartupError(f"road.crg_file: {why}")
                self._share(road)
            self.create_subscription(RoadProfileMsg, "road_profile", self._on_profile, ROAD_PROFILE_QOS)
            self.create_subscription(RoadSurfaceMsg, "road_surface", self._on_surface, ROAD_PROFILE_QOS)
        except BaseException:
            self.destroy_node()
            raise
        self.get_logger().info(
            f"{len(self.wheels)} wheels: "
            + ", ".join(f"{w.get_fully_qualified_name()} (n_width {w.params.cam.n_width})" for w in self.wheels)
            + (f"; road: {self.road.summary}" if self.road else "; waiting for road_surface or road_profile")
        )

    def _check(self, road: Road) -> str:
        """'' when every wheel's effects can run on the road, else the first reason."""
        for w in self.wheels:
            try:
                Model.check(w.params, road.road)
            except ParameterError as e:
                return f"wheel {w.get_name()}: {e}"
        return ""

    def _share(self, road: Road) -> None:
        for w in self.wheels:
            w.use_road(road)
        self.road = road
        self.get_logger().info(f"road shared by {len(self.wheels)} wheels: {road.summary}")

    def _receive(self, build: Any, msg: Any, topic: str) -> None:
        try:
            road = build(msg)
        except RoadRejected as e:
            self.get_logger().error(f"{topic} rejected: {e} (previous road kept)")
            for w in self.wheels:
                w._reject_road(f"{topic} rejected: {e}", str(e))
            return
        why = self._check(road)
        if why:
            self.get_logger().error(f"{topic} rejected: {why} (previous road kept)")
            for w in self.wheels:
                w._reject_road(f"{topic} rejected: {why}", why)
            return
        self._share(road)

    def _on_profile(self, msg: RoadProfileMsg) -> None:
        self._receive(from_profile_msg, msg, "road_profile")

    def _on_surface(self, msg: RoadSurfaceMsg) -> None:
        self._receive(from_surface_msg, msg, "road_surface")

    def nodes(self) -> list[Node]:
        return [self, *self.wheels]

    def destroy_node(self) -> None:
        for w in getattr(self, "wheels", []):
            try:
                w.destroy_node()
            except Exception:  # pragma: no cover - already torn down
                pass
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """Console script ``tire_enveloping_vehicle``; exit status 2 on bad parameters."""

    def build(args: list[str]) -> tuple[Node, list[Node], str]:
        host = VehicleHost(base=_params_base(args))
        return host, host.nodes(), str(host.settings["node.executor"])

    return run_process(PROG, argv, build)


if __name__ == "__main__":
    sys.exit(main())
