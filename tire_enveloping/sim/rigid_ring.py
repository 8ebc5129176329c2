"""A reference rigid-ring tyre simulator: the ``tire_enveloping`` node's peer in a simulation loop.

A *reference peer*, deliberately small, not MF-Swift: it exists to run the node the way a
rigid-ring simulator does (wheel-centre pose out, effective road plane and force back, step
after step) and to test that loop. It has no slip, no rotational ring/rim dynamics, no
lateral/camber DOF and no tread/contact-patch dynamics.

Mechanics (SI, z up, x forward; all linear except the contact)
-----------------------------------------------------------------
* Rim (axle): moves forward at the set speed ``v``. Vertically either fixed (``axle: rig``,
  a flat-plank/drum rig: height from the static load or given) or a quarter car
  (``axle: quarter_car``): rim/unsprung mass ``m_a`` under a sprung mass ``m_s`` on a
  suspension spring/damper ``c_s``/``k_s``, gravity on every mass; ``m_s`` is chosen so the
  static contact force equals ``load``.
* Ring (belt): rigid, mass ``m_b``, hung from the rim by the sidewall: vertical spring/damper
  ``c_bz``/``k_bz`` and longitudinal ``c_bx``/``k_bx`` (ring centre relative to the rim
  centre, zero at no load). Under load the ring rides up relative to the rim by
  ``(F_c - m_b g)/c_bz``.
* Contact: the ring centre is published as ``wheel_center`` (x = rim x + ring's longitudinal
  offset, z = ring height); the node answers with the effective road plane and its vertical
  force ``F_c`` (``enveloping_state.fz``), which acts on the ring, upward. So the *residual
  vertical stiffness* between ring and effective road of a rigid-ring model IS the node's
  load-deflection law here (rho = (w + R0 - z)/cos(beta_y), with every enabled effect): no
  extra series spring. Consequence, stated honestly: the node's ``tire.vertical_stiffness``
  is the whole tyre's static stiffness, so in series with the sidewall the loop's static
  vertical stiffness is 1/(1/C_z + 1/c_bz), softer by about C_z/c_bz (~12 % for Tire A);
  a re-parametrised residual stiffness (MF-Swift's c_r = C_z c_bz/(c_bz - C_z)) would need
  the node's C_z0 changed, which we leave to the user's tyre YAML.
* Longitudinal: the effective plane tilts the contact force: F_x = -F_c tan(beta_y) on the
  ring (backward when the road rises ahead), the only driver of the ring's x DOF (no
  rolling resistance, no brake/drive torque). ``ring.longitudinal: false`` locks it.

Integration: an exponential integrator per step. Over one step the system is linear: the
sidewall and suspension exactly, the contact force linearised about the node's answer with the
node's own stiffness, F_c(z) = F_k + k_z/cos(beta) (z_k - z) (``enveloping_state.stiffness``),
and the step ``exp(A dt)`` (:func:`expm` of the 9x9 augmented matrix) is exact for that
linear system. Unconditionally stable (a 1e9 N/m "rigid" sidewall at 0.1 s steps is fine),
no numerical damping, and the coupling is linearly implicit in the contact. The step is
``dt = max_travel / v`` (1 mm of travel by default, resolving the cleat), capped at ``max_dt``:
simulated time, however slowly that runs. What is held over a step: the road's dependence on
x (the answer to pose k is for the road at x_k; 1 mm) and, free running, the answer itself
is one step old (explicit coupling, corrected to first order by the linearisation in z).

Measured (test/test_rigid_ring.py, Tire A, 3500 N, rig at the fixed-axle height, the cleat):
quasi-static with a 1e9 N/m critically damped sidewall the loop reproduces the node's own
fixed-axle force to 0.87 N; with the tyre's sidewall at 10 / 20 / 40 km/h the hub force
departs from the quasi-static one by 133 / 316 / 648 N and the ring rings on (80 Hz) after
the cleat.

ROS interface (:class:`RigidRingPeer`)
--------------------------------------
pub ``wheel_center`` (PoseStamped, reliable depth 10), ``road_profile`` (reliable, transient
local, depth 1: a restarted node gets it again), ``rim_center`` (PoseStamped: the axle),
``axle_force`` (WrenchStamped: the sidewall force on the rim, what a hub load cell measures,
force.x and force.z; these two are always recorded, and sent over DDS only while someone
subscribes, checked every 0.5 s); sub ``effective_road_plane``, ``enveloping_state``, ``vertical_force``, ``contact_force``
(raw, deep) and ``/diagnostics``. Stamps are simulated time ``t0 + k dt``.

Modes
-----
* ``lockstep``: pose k is published, the peer waits until all four answers for pose k
  arrived (matched by stamp), then integrates step k. Deterministic; the rate reached
  (steps per wall second) is reported. If nothing comes within ``answer_timeout`` (1 s) the
  gap is reported (log + :attr:`PeerStats.gaps`) and pose k re-sent every ``resend_period``
  until the node answers (e.g. after a restart; the peer resumes) or ``node_timeout``
  (10 s) passes: then :class:`NodeTimeout` says what was awaited. (Re-sent copies are not
  recorded: the bag has one pose per step; duplicate answers are recorded and counted stale.)
* ``free_running``: steps are paced at ``rate_hz`` (1 kHz) on the wall clock. Step k
  integrates with the answer to pose k-1 if it has arrived; if not it is counted *late*
  and the newest answer is held (zero-order hold); the peer never waits. Answers that never
  come (after a short settle at the end) are *lost*. A silence longer than ``answer_timeout``
  that ends is reported as a gap too; one longer than ``node_timeout`` is a NodeTimeout.
  Per-pose latency (publish to the reader's reception stamp of the last of the four
  answers) is kept. For speed the answers are taken straight from the four readers
  (``_poll_answers``, ~2 us a take against ~40 us per executor ``spin_once`` on this VM), the
  pose goes out as pre-encoded CDR right after the ring step, and the pacing sleeps to 250 us
  before each step and busy-waits the rest (a sleep overshoots by 0.1-0.2 ms here); the
  executor runs every 20 steps for /diagnostics, timers and clients. Each step's start lag
  (how long after its wall-clock target it began) is kept; steps begun more than one
  period late are counted as *behind* (the loop itself could not keep the pace).
* Either mode with the node *composed* into this process (``serve``): the node's answers
  arrive inside the pose's publish, so none is ever late; what remains is whether the loop
  (ring step + node step + recording) keeps the pace: ``behind``.

Before the run, :meth:`RigidRingPeer.initialise` does the start-up handshake with probe poses
on the flat road (retried until one comes back, as the DDS client does), finds the static
equilibrium by Newton iterations on the node's own answers (force and stiffness), then calls
the node's ``~/reset`` so the run starts from the virgin tyre.

Parameters: a ROS parameter YAML (``config/rigid_ring_tire_a.yaml``), keys ``ring.*``,
``rim.*``, ``suspension.*`` (the mechanics, :class:`RingParams`) and ``sim.*`` (the run,
:class:`PeerConfig`). Run: ``tire_enveloping_rigid_ring --ros-args --params-file
config/rigid_ring_tire_a.yaml -p sim.bag:=out/loop.mcap`` beside a ``tire_enveloping_node``.
"""
from __future__ import annotations

import gc
import math
import os
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np
import yaml

from ..io.codec import (decode_effective_road_plane, decode_enveloping_state, decode_stamp,
                        encode_pose_stamped, encode_wrench_stamped)
from ..io.names import (CONTACT_FORCE, EFFECTIVE_ROAD_PLANE, EFFECTIVE_ROAD_PLANE_TYPE,
                        ENVELOPING_STATE, ENVELOPING_STATE_TYPE, VERTICAL_FORCE, WRENCH_STAMPED)


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-12 Taylor polynomial.

    For the 9x9 step matrices here it is ~20x faster than scipy.linalg.expm (whose per-call
    overhead dominates at this size) and accurate to ~1e-15 relative (norm scaled below 0.5).
    """
    norm = float(np.abs(m).sum(axis=1).max())
    sq = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    a = m / (2.0 ** sq)
    n = a.shape[0]
    result = np.eye(n)
    term = np.eye(n)
    for j in range(1, 13):
        term = term @ a / j
        result = result + term
    for _ in range(sq):
        result = result @ result
    return result

G = 9.81


# =============================================================================================
# Parameters
# =============================================================================================
@dataclass(frozen=True)
class RingParams:
    """Rigid-ring mechanics (see the module doc). YAML key = ``ring.<name>`` etc., see KEYS."""

    ring_mass: float = 7.6                  # m_b [kg]
    c_bz: float = 1.7e6                     # sidewall vertical stiffness [N/m]
    k_bz: float = 400.0                     # sidewall vertical damping [N s/m]
    c_bx: float = 1.7e6                     # sidewall longitudinal stiffness [N/m]
    k_bx: float = 400.0                     # sidewall longitudinal damping [N s/m]
    longitudinal: bool = True               # ring x DOF driven by F_x = -F_c tan(beta_y)
    rim_mass: float = 25.0                  # quarter car: rim + unsprung mass m_a [kg]
    suspension_stiffness: float = 2.0e4     # c_s [N/m]
    suspension_damping: float = 1.5e3       # k_s [N s/m]
    gravity: float = G                      # [m/s^2]

    KEYS = {"ring.mass": "ring_mass", "ring.c_bz": "c_bz", "ring.k_bz": "k_bz",
            "ring.c_bx": "c_bx", "ring.k_bx": "k_bx", "ring.longitudinal": "longitudinal",
            "rim.mass": "rim_mass", "suspension.stiffness": "suspension_stiffness",
            "suspension.damping": "suspension_damping", "gravity": "gravity"}

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name != "longitudinal" and not (math.isfinite(v) and v >= 0):
                raise ValueError(f"rigid ring: {f.name} must be finite and >= 0, got {v!r}")
        if self.ring_mass <= 0:
            raise ValueError("rigid ring: ring.mass must be > 0")

    def with_values(self, **kw: Any) -> "RingParams":
        return replace(self, **kw)

    def stiff(self, stiffness: float = 1e9) -> "RingParams":
        """A (nearly) rigid sidewall, critically damped: the fixed-axle limit."""
        crit = 2.0 * math.sqrt(stiffness * self.ring_mass)
        return replace(self, c_bz=stiffness, k_bz=crit, c_bx=stiffness, k_bx=crit)

    def vertical_mode_hz(self, contact_stiffness: float) -> float:
        """Undamped ring vertical mode on a fixed rim with the contact stiffness [Hz]."""
        return math.sqrt((self.c_bz + contact_stiffness) / self.ring_mass) / (2 * math.pi)


@dataclass(frozen=True)
class PeerConfig:
    """The run: ``sim.<name>`` in the YAML (``sim.axle_height``: NaN = from ``sim.load``)."""

    mode: str = "lockstep"          # lockstep | free_running
    axle: str = "rig"               # rig (fixed axle height) | quarter_car
    speed_kmh: float = 10.0
    load: float = 3500.0            # static contact force [N] (rig without axle_height; quarter car)
    axle_height: float = math.nan   # rig: fixed rim height [m]; NaN: found from load
    x_start: float = -0.5           # rim x at the first pose [m]
    x_end: float = 0.5              # rim x at the last pose [m]
    max_travel: float = 1e-3        # travel per step [m] (dt = max_travel / v)
    max_dt: float = 0.1             # step cap [s]
    duration: float = 0.0           # > 0: run this long in simulated time instead of to x_end [s]
    rate_hz: float = 1000.0         # free_running pace [Hz]
    t0: float = 1.0                 # first stamp [s]
    answer_timeout: float = 1.0     # lockstep: silence after which a gap is reported [s]
    node_timeout: float = 10.0      # silence after which the run fails [s]
    start_timeout: float = 20.0     # start-up handshake [s]
    resend_period: float = 0.2      # lockstep gap: re-send period of the awaited pose [s]
    settle: float = 1.0             # free_running: wait for late answers at the end [s]
    node_name: str = "tire_enveloping"
    bag: str = ""                   # record every topic here (bare .mcap); '' = no bag
    profile: str = "cleat"          # cleat (thesis Fig. 2.5 trapezoid) | flat

    def __post_init__(self) -> None:
        if self.mode not in ("lockstep", "free_running"):
            raise ValueError(f"sim.mode must be lockstep or free_running, got {self.mode!r}")
        if self.axle not in ("rig", "quarter_car"):
            raise ValueError(f"sim.axle must be rig or quarter_car, got {self.axle!r}")
        if not self.speed_kmh > 0:
            raise ValueError("sim.speed_kmh must be > 0")

    @property
    def speed(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def dt(self) -> float:
        return min(self.max_travel / self.speed, self.max_dt)

    @property
    def steps(self) -> int:
        if self.duration > 0:
            return int(math.floor(self.duration / self.dt)) + 1
        return int(math.floor((self.x_end - self.x_start) / (self.speed * self.dt) + 1e-9)) + 1


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Flat dotted parameters of a ROS parameter file (``/**:`` section, nested or dotted)."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    section = data.get("/**", next(iter(data.values()), {})) if isinstance(data, dict) else {}
    params = (section or {}).get("ros__parameters", {}) or {}
    flat: dict[str, Any] = {}

    def walk(prefix: str, d: Mapping[str, Any]) -> None:
        for k, v in d.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, Mapping):
                walk(key, v)
            else:
                flat[key] = v
    walk("", params)
    return flat


def params_from_flat(flat: Mapping[str, Any], source: str = "parameters") -> tuple[RingParams, PeerConfig]:
    ring_kw, cfg_kw = {}, {}
    cfg_names = {f.name for f in fields(PeerConfig)}
    for key, value in flat.items():
        if key in RingParams.KEYS:
            ring_kw[RingParams.KEYS[key]] = bool(value) if key == "ring.longitudinal" else float(value)
        elif key.startswith("sim.") and key[4:] in cfg_names:
            name = key[4:]
            default = getattr(PeerConfig, name)
            cfg_kw[name] = (str(value) if isinstance(default, str) else float(value))
        elif key.startswith(("ring.", "rim.", "suspension.", "sim.")) or key == "gravity":
            raise ValueError(f"{source}: unknown parameter '{key}'")
    return RingParams(**ring_kw), PeerConfig(**cfg_kw)


def load_ring_yaml(path: str | os.PathLike[str], **overrides: Any) -> tuple[RingParams, PeerConfig]:
    """(RingParams, PeerConfig) from a rigid-ring YAML; ``overrides`` are PeerConfig fields."""
    ring, cfg = params_from_flat(load_yaml(path), str(path))
    return ring, replace(cfg, **overrides) if overrides else cfg


# =============================================================================================
# Dynamics (pure numpy)
# =============================================================================================
# State: z_b, w_b (ring vertical), u_b, wu_b (ring x relative to the rim), z_a, w_a (rim),
# z_s, w_s (sprung mass).
IZB, IWB, IUB, IWU, IZA, IWA, IZS, IWS = range(8)


@dataclass
class RingState:
    y: np.ndarray                     # the 8 states above
    x_rim: float

    @property
    def z_ring(self) -> float:
        return float(self.y[IZB])

    @property
    def x_ring(self) -> float:
        return self.x_rim + float(self.y[IUB])


@dataclass
class Contact:
    """The node's answer used for a step: force, dF/drho, slope; plus the pose it was for."""

    fz: float
    stiffness: float
    slope: float
    z_pose: float


class RigidRingDynamics:
    """Rim + rigid ring (+ quarter car) stepped with the exponential integrator (module doc)."""

    def __init__(self, ring: RingParams, cfg: PeerConfig) -> None:
        self.p, self.cfg = ring, cfg
        self.quarter_car = cfg.axle == "quarter_car"
        self.m_s = 0.0
        self.l0 = 0.0

    # --- static equilibrium ---------------------------------------------------------------
    def initial_state(self, z_ring: float, fz: float) -> RingState:
        """The static state with the ring at ``z_ring`` carrying contact force ``fz``."""
        p, g = self.p, self.p.gravity
        y = np.zeros(8)
        y[IZB] = z_ring
        y[IZA] = z_ring - (fz - p.ring_mass * g) / p.c_bz
        if self.quarter_car:
            self.m_s = fz / g - p.rim_mass - p.ring_mass
            if self.m_s <= 0:
                raise ValueError(f"quarter car: load {fz:g} N is less than the weight of rim and ring")
            y[IZS] = y[IZA] + 0.3
            self.l0 = y[IZS] - y[IZA] + self.m_s * g / p.suspension_stiffness
        return RingState(y, self.cfg.x_start)

    def sidewall_residual(self, z_ring: float, z_rim: float, fz: float) -> float:
        """Ring vertical equilibrium residual on a fixed rim [N]."""
        return fz - self.p.ring_mass * self.p.gravity - self.p.c_bz * (z_ring - z_rim)

    # --- one step ---------------------------------------------------------------------------
    def _system(self, c: Contact) -> np.ndarray:
        p, g = self.p, self.p.gravity
        mb = p.ring_mass
        cosb = math.cos(c.slope)
        kc = max(c.stiffness, 0.0) / cosb if c.fz > 0 else 0.0
        f0 = c.fz + kc * c.z_pose          # contact F = f0 - kc z_b
        tb = math.tan(c.slope) if p.longitudinal else 0.0
        A = np.zeros((9, 9))
        # kinematics
        A[IZB, IWB] = A[IUB, IWU] = 1.0
        # ring vertical
        A[IWB, IZB] = (-p.c_bz - kc) / mb
        A[IWB, IWB] = -p.k_bz / mb
        A[IWB, IZA] = p.c_bz / mb
        A[IWB, IWA] = p.k_bz / mb
        A[IWB, 8] = (f0 - mb * g) / mb
        # ring longitudinal (relative to the rim, which moves at constant speed)
        if p.longitudinal:
            A[IWU, IUB] = -p.c_bx / mb
            A[IWU, IWU] = -p.k_bx / mb
            A[IWU, IZB] = tb * kc / mb
            A[IWU, 8] = -tb * f0 / mb
        if self.quarter_car:
            ma, ms = p.rim_mass, self.m_s
            cs, ks = p.suspension_stiffness, p.suspension_damping
            A[IZA, IWA] = A[IZS, IWS] = 1.0
            A[IWA, IZB] = p.c_bz / ma
            A[IWA, IWB] = p.k_bz / ma
            A[IWA, IZA] = (-p.c_bz - cs) / ma
            A[IWA, IWA] = (-p.k_bz - ks) / ma
            A[IWA, IZS] = cs / ma
            A[IWA, IWS] = ks / ma
            A[IWA, 8] = (-cs * self.l0 - ma * g) / ma
            A[IWS, IZS] = -cs / ms
            A[IWS, IWS] = -ks / ms
            A[IWS, IZA] = cs / ms
            A[IWS, IWA] = ks / ms
            A[IWS, 8] = (cs * self.l0 - ms * g) / ms
        return A

    def step(self, s: RingState, c: Contact, dt: float) -> RingState:
        """Advance ``dt`` with the contact linearised about ``c`` (exact for that linear system)."""
        phi = expm(self._system(c) * dt)
        y1 = phi[:8, :8] @ s.y + phi[:8, 8]
        return RingState(y1, s.x_rim + self.cfg.speed * dt)

    def axle_force(self, s: RingState) -> tuple[float, float]:
        """Sidewall force on the rim (x, z) [N]: what a hub load cell measures (z up = load)."""
        p, y = self.p, s.y
        fz = p.c_bz * (y[IZB] - y[IZA]) + p.k_bz * (y[IWB] - y[IWA])
        fx = (p.c_bx * y[IUB] + p.k_bx * y[IWU]) if p.longitudinal else 0.0
        return float(fx), float(fz)


# =============================================================================================
# The ROS 2 peer
# =============================================================================================
class NodeTimeout(RuntimeError):
    """The tire_enveloping node did not answer in time; the message says what was awaited."""


@dataclass
class PeerStats:
    steps: int = 0
    wall_time: float = 0.0
    rate_hz: float = 0.0                # steps per wall second reached
    late: int = 0                       # free running: answer not there when needed
    lost: int = 0                       # free running: never arrived
    stale: int = 0                      # answers for poses no longer awaited (duplicates)
    overruns: int = 0                   # free running: the peer itself fell behind the pace
    behind: int = 0                     # free running: steps begun more than one period late
    gaps: list[dict[str, float]] = field(default_factory=list)   # lockstep: node silences
    resent: int = 0
    node_diagnostics: dict[str, str] = field(default_factory=dict)   # last node status values


class PlaneValues(NamedTuple):
    """The EffectiveRoadPlane fields after the header (names.PLANE_FIELDS order)."""

    x: float
    height: float
    slope: float
    curvature: float
    deflection: float
    contact_half_length: float
    tandem_base: float
    front_cam_z: float
    rear_cam_z: float
    y: float
    heading: float
    inclination: float
    banking: float
    normal_x: float
    normal_y: float
    normal_z: float
    row_heights: np.ndarray


class StateValues(NamedTuple):
    fz: float
    fz_symmetric: float
    stiffness: float
    cycle_count: float
    stiffness_scale: float


def parse_after_header(raw: bytes, kind: str) -> PlaneValues | StateValues:
    """The fields after the std_msgs/Header of an EffectiveRoadPlane (``kind='plane'``) or an
    EnvelopingState (``'state'``), decoded by :mod:`tire_enveloping.io.codec` (either byte
    order; about 20x faster than rclpy's deserialize_message)."""
    if kind == "plane":
        return PlaneValues(*decode_effective_road_plane(raw)[3:])
    return StateValues(*decode_enveloping_state(raw)[3:])


@dataclass
class _Answer:
    plane: Any = None
    state: Any = None
    force: bool = False
    contact: bool = False
    t_done: int = 0
    t_last: int = 0

    @property
    def complete(self) -> bool:
        return self.plane is not None and self.state is not None and self.force and self.contact


RUN_FIELDS = ("t", "x_rim", "z_rim", "x_ring", "z_ring", "vz_ring", "u_ring", "z_sprung",
              "fz", "stiffness", "height", "slope", "curvature", "deflection",
              "axle_fx", "axle_fz", "latency", "late", "start_lag")


class RigidRingPeer:
    """The simulator as a ROS 2 node in its own Context (or the global one).

    ``hooks``: {step: callable(peer, step)} run just before pose ``step`` is published, with
    ``peer.current`` = (x, z, stamp_ns) of that pose (tests use them to restart the node,
    replace the profile, inject NaN poses or a flood).

    ``serve``: called right after every ``wheel_center`` publish; with the node composed into
    this process (same Context) it is the node's ``process_pending``, so the answers are in
    this peer's readers when it returns (see :func:`tire_enveloping.sim.closed_loop.run_closed_loop`).
    """

    def __init__(self, ring: RingParams, cfg: PeerConfig, *, context: Any = None,
                 road: Any = None, recorder: Any = None, logger: Callable[[str], None] | None = None,
                 hooks: Mapping[int, Callable[["RigidRingPeer", int], None]] | None = None,
                 serve: Callable[[], Any] | None = None) -> None:
        import uuid

        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, WrenchStamped
        from rcl_interfaces.srv import GetParameters
        from std_srvs.srv import Trigger
        from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState
        from tire_enveloping_msgs.msg import RoadProfile as RoadProfileMsg

        from ..ros.node import ROAD_PROFILE_QOS, make_executor

        self.ring, self.cfg = ring, cfg
        self.dyn = RigidRingDynamics(ring, cfg)
        self.recorder = recorder
        self.hooks = dict(hooks or {})
        self.serve = serve
        self.stats = PeerStats()
        self._log = logger or (lambda s: print(f"rigid_ring: {s}", file=sys.stderr))
        self._types = dict(pose=PoseStamped, wrench=WrenchStamped, plane=EffectiveRoadPlane,
                           state=EnvelopingState, profile=RoadProfileMsg, diag=DiagnosticArray)
        self.node = Node(f"rigid_ring_{uuid.uuid4().hex[:8]}", context=context)
        n = self.node
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        pose_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self.pub_pose = n.create_publisher(PoseStamped, "wheel_center", pose_qos)
        self.pub_profile = n.create_publisher(RoadProfileMsg, "road_profile", ROAD_PROFILE_QOS)
        self.pub_rim = n.create_publisher(PoseStamped, "rim_center", pose_qos)
        self.pub_axle = n.create_publisher(WrenchStamped, "axle_force", pose_qos)
        self._answers: OrderedDict[int, _Answer] = OrderedDict()
        self._awaited_min = -1           # answers stamped below this are stale
        self.diag_count = 0              # node statuses received
        self._events = 0                 # subscription callbacks run (see _drain)
        self.recording = False           # off during the start-up probes (their answers too)
        self._rim_listeners = True       # rim_center/axle_force go out over DDS only when
        n.create_timer(0.5, self._check_listeners)   # someone listens (saves ~0.15 ms a step)
        # The four answer readers sit on their own node: the executor delivers them in lockstep
        # and start-up; free running takes them directly (see _poll_answers).
        self.rx_node = rx = Node(f"{n.get_name()}_rx", context=context)
        self.subs = [
            rx.create_subscription(EffectiveRoadPlane, "effective_road_plane",
                                   lambda raw: self._on_output("plane", raw), deep, raw=True),
            rx.create_subscription(EnvelopingState, "enveloping_state",
                                   lambda raw: self._on_output("state", raw), deep, raw=True),
            rx.create_subscription(WrenchStamped, "vertical_force",
                                   lambda raw: self._on_output("force", raw), deep, raw=True),
            rx.create_subscription(WrenchStamped, "contact_force",
                                   lambda raw: self._on_output("contact", raw), deep, raw=True),
        ]
        self._rx = list(zip(("plane", "state", "force", "contact"), self.subs))
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, QoSProfile(depth=50), raw=True)
        self.cli_reset = n.create_client(Trigger, f"/{cfg.node_name}/reset")
        self.cli_get = n.create_client(GetParameters, f"/{cfg.node_name}/get_parameters")
        self.executor = make_executor("events", context=context)
        self.executor.add_node(n)
        self.executor.add_node(rx)
        self._sim_ns = self._t0_ns = int(round(cfg.t0 * 1e9))
        self.road = road
        self.current: tuple[float, float, int] = (math.nan, math.nan, self._t0_ns)

    # --- recording and callbacks ---------------------------------------------------------------
    def _record(self, topic: str, msgtype: str, log_ns: int, raw: bytes, always: bool = False) -> None:
        if self.recorder is not None and (self.recording or always):
            self.recorder.write_raw(topic, msgtype, max(int(log_ns), 0), raw)

    def _drain(self, limit: int = 200) -> None:
        """Run every callback that is due now (spin_once runs one at a time: a peer that only
        spins while it waits would fall behind its own readers when the machine is busy)."""
        spin_once = self.executor.spin_once
        for _ in range(limit):
            before = self._events
            spin_once(timeout_sec=0.0)
            if self._events == before:
                return

    def _poll_answers(self, wall_to_perf: int) -> int:
        """Take every answer waiting in the four readers, without the executor (free running).

        ~2 us per take against ~40 us per EventsExecutor.spin_once on this machine; the arrival
        time is the reader's reception stamp (system clock, moved to perf_counter by
        ``wall_to_perf`` = perf_counter_ns - time_ns), not the moment of the take.
        """
        n = 0
        for kind, sub in self._rx:
            with sub.handle:
                take = sub.handle.take_message
                typ = sub.msg_type
                while True:
                    r = take(typ, True)
                    if r is None:
                        break
                    n += 1
                    self._on_output(kind, r[0], r[1]["received_timestamp"] + wall_to_perf)
        return n

    _OUTPUTS = {"plane": (EFFECTIVE_ROAD_PLANE, EFFECTIVE_ROAD_PLANE_TYPE),
                "state": (ENVELOPING_STATE, ENVELOPING_STATE_TYPE),
                "force": (VERTICAL_FORCE, WRENCH_STAMPED), "contact": (CONTACT_FORCE, WRENCH_STAMPED)}

    def _on_output(self, kind: str, raw: bytes, t_rx: int | None = None) -> None:
        self._events += 1
        if t_rx is None:
            t_rx = time.perf_counter_ns()
        topic, typ = self._OUTPUTS[kind]
        ns = decode_stamp(raw)
        if ns >= self._t0_ns:            # not the start-up probes' (stamped from 1 us)
            self._record(topic, typ, ns, raw)
        if ns < self._awaited_min:
            self.stats.stale += 1
            return
        a = self._answers.get(ns)
        if a is None:
            a = self._answers[ns] = _Answer()
            while len(self._answers) > 2000:        # bounded: never grows with a flood
                self._answers.popitem(last=False)
        if kind == "force" or kind == "contact":
            if getattr(a, kind):
                self.stats.stale += 1
            setattr(a, kind, True)
        elif getattr(a, kind) is not None:
            self.stats.stale += 1
        else:
            setattr(a, kind, parse_after_header(raw, kind))
        if t_rx > a.t_last:
            a.t_last = t_rx
        if a.complete and not a.t_done:
            a.t_done = a.t_last        # the last of the four to arrive (taken in any order)

    def _check_listeners(self) -> None:
        self._rim_listeners = (self.pub_rim.get_subscription_count() > 0
                               or self.pub_axle.get_subscription_count() > 0)

    def _on_diag(self, raw: bytes) -> None:
        self._events += 1
        from rclpy.serialization import deserialize_message
        self._record("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", self._sim_ns, raw)
        msg = deserialize_message(raw, self._types["diag"])
        for s in msg.status:
            if s.name.startswith(f"{self.cfg.node_name}:"):
                self.diag_count += 1
                self.stats.node_diagnostics = {kv.key: kv.value for kv in s.values}
                self.stats.node_diagnostics["message"] = s.message

    # --- publishing ----------------------------------------------------------------------------
    def publish_profile(self, road: Any) -> None:
        from rclpy.serialization import serialize_message

        from ..ros import convert
        self.road = road
        msg = convert.profile_to_msg(road)
        msg.header.stamp = convert.ns_to_stamp(self._sim_ns)
        raw = serialize_message(msg)
        self._record("/road_profile", "tire_enveloping_msgs/msg/RoadProfile", self._sim_ns, raw, always=True)
        self.pub_profile.publish(raw)

    def publish_pose(self, x: float, z: float, ns: int, record: bool = True) -> int:
        """Publish ``wheel_center`` (pre-encoded CDR, io/codec.py: no rclpy message conversion)."""
        sec, nsec = divmod(int(ns), 1_000_000_000)
        raw = encode_pose_stamped(sec, nsec, "road", float(x), 0.0, float(z))
        if record:
            self._record("/wheel_center", "geometry_msgs/msg/PoseStamped", ns, raw)
        t = time.perf_counter_ns()
        self.pub_pose.publish(raw)
        if self.serve is not None:
            self.serve()
        return t

    def _publish_rim(self, s: RingState, ns: int) -> tuple[float, float]:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        raw = encode_pose_stamped(sec, nsec, "road", float(s.x_rim), 0.0, float(s.y[IZA]))
        self._record("/rim_center", "geometry_msgs/msg/PoseStamped", ns, raw)
        if self._rim_listeners:
            self.pub_rim.publish(raw)
        fx, fz = self.dyn.axle_force(s)
        raw = encode_wrench_stamped(sec, nsec, "road", fx, 0.0, fz, 0.0, 0.0, 0.0)
        self._record("/axle_force", "geometry_msgs/msg/WrenchStamped", ns, raw)
        if self._rim_listeners:
            self.pub_axle.publish(raw)
        return fx, fz

    # --- waiting -------------------------------------------------------------------------------
    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not cond():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(left, 0.01))
            if self.recorder is not None:
                self.recorder.maybe_flush()
        return True

    def _take(self, ns: int) -> _Answer | None:
        a = self._answers.get(ns)
        if a is not None and a.complete:
            del self._answers[ns]
            return a
        return None

    def _wait_matched(self) -> None:
        ok = self.spin_until(lambda: (self.pub_pose.get_subscription_count() > 0
                                      and all(s.get_publisher_count() > 0 for s in self.subs)
                                      and self.cli_reset.service_is_ready()
                                      and self.cli_get.service_is_ready()),
                             self.cfg.start_timeout)
        if not ok:
            raise NodeTimeout(f"no tire_enveloping node '{self.cfg.node_name}' found within "
                              f"{self.cfg.start_timeout:g} s (wheel_center subscriber, outputs and "
                              f"/{self.cfg.node_name}/reset missing): is it running on this ROS_DOMAIN_ID?")

    def exchange(self, x: float, z: float, ns: int, timeout: float, what: str,
                 resend: float | None = None) -> _Answer:
        """Publish a pose and wait for its four answers, re-sending every ``resend`` s."""
        self._awaited_min = ns
        t_end = time.monotonic() + timeout
        while True:
            self.publish_pose(x, z, ns, record=False)
            period = resend if resend is not None else timeout
            got = self.spin_until(lambda: ns in self._answers and self._answers[ns].complete,
                                  min(period, max(t_end - time.monotonic(), 0.0)))
            if got:
                return self._take(ns)  # type: ignore[return-value]
            if time.monotonic() >= t_end:
                raise NodeTimeout(f"the tire_enveloping node did not answer {what} (pose x={x:.6g} m "
                                  f"z={z:.6g} m stamped {ns / 1e9:.9f} s) within {timeout:g} s: no "
                                  "complete effective_road_plane/enveloping_state/vertical_force"
                                  + self._diag_hint())

    def _diag_hint(self) -> str:
        d = self.stats.node_diagnostics
        return f" (node's last /diagnostics: {d.get('message', '')})" if d else ""

    def _call(self, client: Any, req: Any, what: str) -> Any:
        """Call a service, re-trying each second (a request sent before the server's reader
        matched ours is lost) until ``node_timeout``."""
        deadline = time.monotonic() + self.cfg.node_timeout
        while True:
            self.spin_until(client.service_is_ready, max(deadline - time.monotonic(), 0.0))
            fut = client.call_async(req)
            if self.spin_until(fut.done, min(1.0, max(deadline - time.monotonic(), 0.0))):
                return fut.result()
            client.remove_pending_request(fut)
            if time.monotonic() >= deadline:
                raise NodeTimeout(f"no response from {what} within {self.cfg.node_timeout:g} s")

    def reset_node(self) -> None:
        from std_srvs.srv import Trigger
        self._call(self.cli_reset, Trigger.Request(), f"/{self.cfg.node_name}/reset")

    def node_parameters(self, names: list[str]) -> dict[str, Any]:
        from rclpy.parameter import parameter_value_to_python
        from rcl_interfaces.srv import GetParameters
        r = self._call(self.cli_get, GetParameters.Request(names=names),
                       f"/{self.cfg.node_name}/get_parameters")
        return {k: parameter_value_to_python(v) for k, v in zip(names, r.values)}

    # --- start-up --------------------------------------------------------------------------------
    def initialise(self) -> tuple[RingState, Contact]:
        """Handshake, static equilibrium on the flat road at x_start (Newton), node reset."""
        cfg, dyn = self.cfg, self.dyn
        if self.road is None:
            from ..model.road import RoadProfile, trapezoidal_cleat
            self.road = (trapezoidal_cleat() if cfg.profile == "cleat"
                         else RoadProfile(np.array([-10.0, 10.0]), np.zeros(2)))
        self.publish_profile(self.road)
        self._wait_matched()
        tp = self.node_parameters(["tire.unloaded_radius", "tire.vertical_stiffness"])
        r0, cz = float(tp["tire.unloaded_radius"]), float(tp["tire.vertical_stiffness"])
        x0 = cfg.x_start
        probe_ns = [0]

        def probe(z: float, timeout: float, resend: float | None = None) -> _Answer:
            probe_ns[0] += 1000
            return self.exchange(x0, z, probe_ns[0], timeout, "a start-up probe", resend)

        self.reset_node()
        fixed_rim = cfg.axle == "rig" and math.isfinite(cfg.axle_height)
        z = (cfg.axle_height + cfg.load / self.ring.c_bz if fixed_rim else r0 - cfg.load / cz)
        a = probe(z, cfg.start_timeout, resend=0.2)     # proves the whole path (volatile topics)
        for _ in range(50):
            f, k = a.state.fz, a.state.stiffness
            if fixed_rim:
                res = self.dyn.sidewall_residual(z, cfg.axle_height, f)
                dz = res / (self.ring.c_bz + k) if k > 0 else 1e-4
            else:
                res = f - cfg.load
                dz = res / k if k > 0 else -1e-4
            if abs(res) < 1e-6 * max(cfg.load, 1.0) and abs(dz) < 1e-12:
                break
            z += dz
            a = probe(z, cfg.node_timeout)
        f = a.state.fz
        if fixed_rim:
            s = dyn.initial_state(z, f)
            s.y[IZA] = cfg.axle_height
        else:
            s = dyn.initial_state(z, f)
        self.reset_node()
        self._answers.clear()
        self.recording = True
        return s, Contact(f, a.state.stiffness, a.plane.slope, z)

    # --- the run ---------------------------------------------------------------------------------
    def run(self) -> dict[str, np.ndarray]:
        cfg = self.cfg
        s, contact = self.initialise()
        gc.collect()
        gc.freeze()     # start-up objects (modules, rclpy, numpy) never scanned again by the cyclic GC
        n, dt = cfg.steps, cfg.dt
        dt_ns = int(round(dt * 1e9))
        t0_ns = int(round(cfg.t0 * 1e9))
        out = {k: np.full(n, np.nan) for k in RUN_FIELDS}
        self._log(f"{cfg.mode}, {cfg.axle}, {cfg.speed_kmh:g} km/h, {n} steps of {dt * 1e3:.4g} ms "
                  f"({cfg.speed * dt * 1e3:.3g} mm)")
        t_wall0 = time.perf_counter()
        if cfg.mode == "lockstep":
            self._run_lockstep(s, n, dt, dt_ns, t0_ns, out)
        else:
            self._run_free(s, contact, n, dt, dt_ns, t0_ns, out)
        wall = time.perf_counter() - t_wall0
        st = self.stats
        st.wall_time = wall
        st.rate_hz = st.steps / wall if wall > 0 else math.nan
        self._log(f"{st.steps} steps in {wall:.2f} s wall: {st.rate_hz:.0f} steps/s; late {st.late}, "
                  f"lost {st.lost}, gaps {len(st.gaps)}, stale answers {st.stale}")
        return out

    def _store(self, out: dict[str, np.ndarray], k: int, s: RingState, ns: int, a: _Answer | None,
               latency: float, late: bool) -> None:
        fx, fz = self._publish_rim(s, ns)
        y = s.y
        out["t"][k] = ns * 1e-9
        out["x_rim"][k], out["z_rim"][k] = s.x_rim, y[IZA]
        out["x_ring"][k], out["z_ring"][k] = s.x_ring, y[IZB]
        out["vz_ring"][k], out["u_ring"][k], out["z_sprung"][k] = y[IWB], y[IUB], y[IZS]
        out["axle_fx"][k], out["axle_fz"][k] = fx, fz
        out["latency"][k], out["late"][k] = latency, float(late)
        if a is not None:
            out["fz"][k], out["stiffness"][k] = a.state.fz, a.state.stiffness
            p = a.plane
            out["height"][k], out["slope"][k] = p.height, p.slope
            out["curvature"][k], out["deflection"][k] = p.curvature, p.deflection

    def _run_lockstep(self, s: RingState, n: int, dt: float, dt_ns: int, t0_ns: int,
                      out: dict[str, np.ndarray]) -> None:
        cfg = self.cfg
        for k in range(n):
            ns = t0_ns + k * dt_ns
            self._sim_ns = ns
            x, z = s.x_ring, s.z_ring
            self.current = (x, z, ns)
            hook = self.hooks.get(k)
            if hook is not None:
                hook(self, k)
            self._awaited_min = ns
            t_pub = self.publish_pose(x, z, ns)
            a = None
            if self.spin_until(lambda: ns in self._answers and self._answers[ns].complete,
                               cfg.answer_timeout):
                a = self._take(ns)
            else:
                t_gap = time.monotonic()
                self._log(f"gap: no answer to step {k} (t={ns / 1e9:.6f} s) for {cfg.answer_timeout:g} s; "
                          f"re-sending every {cfg.resend_period:g} s for up to {cfg.node_timeout:g} s")
                a = self.exchange(x, z, ns, cfg.node_timeout - cfg.answer_timeout, f"step {k}",
                                  resend=cfg.resend_period)
                gap = time.monotonic() - t_gap + cfg.answer_timeout
                self.stats.gaps.append({"step": k, "t": ns * 1e-9, "wall_s": gap})
                self._log(f"gap: the node answered step {k} again after {gap:.2f} s; resumed")
            self._store(out, k, s, ns, a, (a.t_done - t_pub) * 1e-9, False)
            self.stats.steps += 1
            c = Contact(a.state.fz, a.state.stiffness, a.plane.slope, z)
            s = self.dyn.step(s, c, dt)
            if self.recorder is not None:
                self.recorder.maybe_flush()

    def _run_free(self, s: RingState, contact: Contact, n: int, dt: float, dt_ns: int, t0_ns: int,
                  out: dict[str, np.ndarray]) -> None:
        cfg = self.cfg
        period = int(round(1e9 / cfg.rate_hz))
        clock = time.perf_counter_ns
        spin_once = self.executor.spin_once
        sent = np.zeros(n, dtype=np.int64)
        pose_z = np.zeros(n)
        held = contact
        start = clock() + 5_000_000
        last_answer_wall = time.monotonic()
        self._awaited_min = -1
        # The answer readers leave the executor for the run (taken directly, _poll_answers); the
        # executor still serves /diagnostics, the listener timer and the clients, every
        # DRAIN_EVERY steps. Waiting is time.sleep to BUSY_WAIT_NS before the target, then a
        # busy wait (a sleep overshoots by ~0.1-0.2 ms here).
        self.executor.remove_node(self.rx_node)
        sleep, busy = time.sleep, self.BUSY_WAIT_NS
        off = time.perf_counter_ns() - time.time_ns()
        # The cyclic GC is off for the loop and collected by hand in small pieces (the young
        # generation with each drain, the middle one every GC_MIDDLE_EVERY steps): an automatic
        # full collection took 32 ms once a minute here, 30 periods behind.
        gc_on = gc.isenabled()
        gc.disable()
        try:
            self._run_free_loop(s, held, n, dt, dt_ns, t0_ns, out, period, start, sent, pose_z,
                                last_answer_wall, sleep, busy, off)
        finally:
            if gc_on:
                gc.enable()
            self._poll_answers(off)
            self.executor.add_node(self.rx_node)
        # Settle: collect what is still due (late answers count as late, never-arrived as lost).
        stamps = {t0_ns + k * dt_ns: k for k in range(n)}
        self._awaited_min = -1
        deadline = time.monotonic() + cfg.settle

        def collect() -> bool:
            for ns_a in [t for t, a in self._answers.items() if a.complete]:
                k = stamps.get(ns_a)
                a = self._answers.pop(ns_a)
                if k is not None and not np.isfinite(out["latency"][k]):
                    self._store_answer(out, k, a, sent[k])
            return bool(np.isfinite(out["latency"]).all())
        while not collect() and time.monotonic() < deadline:
            spin_once(timeout_sec=0.01)
        self._answers.clear()
        self.stats.lost = int(np.sum(~np.isfinite(out["latency"])))

    BUSY_WAIT_NS = 250_000      # free running: busy-wait this long before each step's start
    DRAIN_EVERY = 20            # free running: run the executor's due callbacks every N steps
    GC_MIDDLE_EVERY = 5000      # free running: collect GC generation 1 every N steps (0 with each drain)

    def _run_free_loop(self, s: RingState, held: Contact, n: int, dt: float, dt_ns: int, t0_ns: int,
                       out: dict[str, np.ndarray], period: int, start: int, sent: np.ndarray,
                       pose_z: np.ndarray, last_answer_wall: float, sleep: Callable[[float], None],
                       busy: int, off: int) -> None:
        cfg = self.cfg
        clock = time.perf_counter_ns
        prev_ns = None
        drain_every = self.DRAIN_EVERY
        for k in range(n):
            target = start + k * period
            left = target - clock()
            if left > busy:
                sleep((left - busy) * 1e-9)
            while True:
                left = target - clock()
                if left <= 0:
                    break
            if -left > period:
                self.stats.behind += 1
                if -left > 5 * period:
                    self.stats.overruns += 1
            self._poll_answers(off)
            if k % drain_every == 0:
                self._drain()
                gc.collect(1 if k % self.GC_MIDDLE_EVERY == 0 else 0)
            ns = t0_ns + k * dt_ns
            self._sim_ns = ns
            late = False
            if k > 0:
                a = self._take(prev_ns)
                if a is not None:
                    held = Contact(a.state.fz, a.state.stiffness, a.plane.slope, pose_z[k - 1])
                    self._store_answer(out, k - 1, a, sent[k - 1])
                    now = time.monotonic()
                    if now - last_answer_wall > cfg.answer_timeout:
                        self.stats.gaps.append({"step": k - 1, "t": prev_ns * 1e-9,
                                                "wall_s": now - last_answer_wall})
                        self._log(f"gap: no answers for {now - last_answer_wall:.2f} s before step {k - 1}; "
                                  "resumed")
                    last_answer_wall = now
                else:
                    late = True
                    self.stats.late += 1
                    if time.monotonic() - last_answer_wall > cfg.node_timeout:
                        raise NodeTimeout(f"the tire_enveloping node sent no answer for "
                                          f"{cfg.node_timeout:g} s (free running, step {k})"
                                          f"{self._diag_hint()}")
                s = self.dyn.step(s, held, dt)
            self.current = (s.x_ring, s.z_ring, ns)
            hook = self.hooks.get(k)
            if hook is not None:
                hook(self, k)
            # Publish first, book-keep after: the node's answer is due one period after this.
            sent[k] = self.publish_pose(s.x_ring, s.z_ring, ns)
            pose_z[k] = s.z_ring
            prev_ns = ns
            self._store(out, k, s, ns, None, math.nan, late)
            out["start_lag"][k] = -left * 1e-9
            if len(self._answers) > 1:          # late arrivals of earlier poses
                for ns_a in [t for t, a in self._answers.items() if a.complete]:
                    j = (ns_a - t0_ns) // dt_ns
                    if j == k:                  # (this pose's answer: taken next step)
                        continue
                    a = self._answers.pop(ns_a)
                    if 0 <= j < k and (ns_a - t0_ns) % dt_ns == 0 and not np.isfinite(out["latency"][j]):
                        self._store_answer(out, j, a, sent[j])
            self.stats.steps += 1
            if self.recorder is not None:
                self.recorder.maybe_flush()

    def _store_answer(self, out: dict[str, np.ndarray], k: int, a: _Answer, t_sent: int) -> None:
        out["latency"][k] = (a.t_done - t_sent) * 1e-9 if a.t_done else math.nan
        out["fz"][k], out["stiffness"][k] = a.state.fz, a.state.stiffness
        p = a.plane
        out["height"][k], out["slope"][k] = p.height, p.slope
        out["curvature"][k], out["deflection"][k] = p.curvature, p.deflection

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        try:
            self.node.destroy_node()
        except Exception:
            pass


# =============================================================================================
# Console script
# =============================================================================================
PROG = "tire_enveloping_rigid_ring"


def _cli_flat(args: list[str]) -> dict[str, Any]:
    """The rigid-ring keys from ``--params-file F`` and ``-p key:=value`` (later wins)."""
    flat: dict[str, Any] = {}
    for flag, val in zip(args, args[1:]):
        if flag == "--params-file":
            flat.update(load_yaml(val))
        elif flag == "-p" and ":=" in val:
            k, v = val.split(":=", 1)
            flat[k] = yaml.safe_load(v)
    return flat


def main(argv: list[str] | None = None) -> int:
    """``tire_enveloping_rigid_ring --ros-args --params-file config/rigid_ring_tire_a.yaml``.

    Runs one crossing against a running ``tire_enveloping_node`` (same ROS_DOMAIN_ID),
    records every topic to ``sim.bag`` if set, prints the summary; exit 0, or 1 with one
    line on stderr when the node does not answer, 2 on bad parameters.
    """
    import rclpy
    args = list(sys.argv if argv is None else argv)
    own = args[1:args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if "-h" in own or "--help" in own:
        print(main.__doc__.strip().replace("``", "") + "\n\nParameters (sim.*, ring.*): see "
              "config/rigid_ring_tire_a.yaml; the peer's model is documented in tire_enveloping/sim/rigid_ring.py.")
        return 0
    try:
        ring, cfg = params_from_flat(_cli_flat(args), "parameters")
    except (ValueError, OSError, yaml.YAMLError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    recorder = None
    peer = None
    try:
        if cfg.bag:
            from ..io import BagWriter
            recorder = BagWriter(cfg.bag, "mcap", streaming=True, overwrite=True)
        peer = RigidRingPeer(ring, cfg, recorder=recorder)
        peer.run()
        st = peer.stats
        print(f"{PROG}: {st.steps} steps, {st.rate_hz:.0f} steps/s, late {st.late}, lost {st.lost}, "
              f"gaps {len(st.gaps)}" + (f", bag {cfg.bag}" if cfg.bag else ""))
        return 0
    except NodeTimeout as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        if recorder is not None:
            recorder.close()
        if peer is not None:
            peer.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
