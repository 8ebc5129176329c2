"""Writing runs: a measurement run (wheel-centre poses, the measured force, the road) into a
bag, atomically, through this package's writer or, to get bags "written by another tool",
through rosbags' Writer or ``mcap-ros2-support`` (``backend=``); the messages of a run's road
for other writers.

Reading is :mod:`.runs`; the bag framing :mod:`.writer`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .columns import check_stamps
from .errors import BagError
from .msgtypes import build_msg, stamp_of, typestore
from .names import (
    DEFAULT_FRAME_ID,
    MEASURED_FORCE,
    POSE_STAMPED,
    ROAD_PROFILE,
    ROAD_PROFILE_TYPE,
    ROAD_SURFACE,
    ROAD_SURFACE_TYPE,
    WHEEL_CENTER,
    WRENCH_STAMPED,
)
from .writer import AtomicOutput, BagWriter, resolve_layout
from .runs import ProfileSample, Run, SurfaceSample

__all__ = ["write_run", "pose_columns", "profile_message", "surface_message"]


def _as_run(run_or_arrays: Run | Mapping[str, Any]) -> Run:
    if isinstance(run_or_arrays, Run):
        return run_or_arrays
    d = dict(run_or_arrays)
    profile = d.pop('profile', None)
    if profile is None:
        profile = (d.pop('profile_x'), d.pop('profile_z'))
    stamp_ns = d.pop('stamp_ns', None)
    t = d.pop('t', None)
    if t is None:
        if stamp_ns is None:
            raise BagError(None, 'write_run needs t [s] or stamp_ns [ns]')
        t = np.asarray(stamp_ns) * 1e-9
    try:
        main = {
            'name': d.pop('name', 'run'),
            'x': d.pop('x'),
            'z': d.pop('z'),
            'fz': d.pop('fz', None),
            'frame_id': d.pop('frame_id', DEFAULT_FRAME_ID),
        }
    except KeyError as exc:
        raise BagError(None, f'write_run: missing {exc.args[0]!r}') from None
    extra = set(d) - {
        'profiles',
        'frame_ids',
        'source',
        'warnings',
        'topics',
        'truncated',
        'y',
        'orientation',
        'surfaces',
    }
    if extra:
        raise BagError(
            None,
            f'write_run: unknown key {sorted(extra)[0]!r} (expected x, y, z, t or '
            'stamp_ns, fz, profile, frame_id, orientation, name)',
        )
    return Run(t=t, profile=profile, stamp_ns=stamp_ns, **main, **d)


def write_run(
    path: str | Path,
    run_or_arrays: Run | Mapping[str, Any],
    *,
    layout: str = 'auto',
    overwrite: bool = False,
    extra_topics: Mapping[str, Any] | None = None,
    backend: str = 'fast',
    compression: str = 'none',
) -> Path:
    """Write a measurement bag: /road_profile, /wheel_center and (if fz) /measured_force.

    ``run_or_arrays``: a :class:`Run` or a mapping with ``x``, ``z``, ``t`` (or
    ``stamp_ns``), optional ``fz``, and ``profile=(x, z)`` (or ``profile_x``/``profile_z``).
    ``extra_topics`` maps a topic to either ``(msgtype, columns)`` (one message per pose,
    stamped like the poses, fixed-size types) or a list of rosbags message objects.
    ``backend``: ``'fast'`` (this module's writer), ``'rosbags'`` (rosbags' Writer, rosbag2
    layout only) or ``'mcap_ros2'`` (mcap + mcap-ros2-support, bare .mcap only); the latter
    two exist to produce bags "written by another tool".
    """
    path = Path(path)
    run = _as_run(run_or_arrays)
    stamps = check_stamps(run.stamp_ns, 'pose stamps')
    frame = run.frame_id if run.frame_ids is None else run.frame_ids
    store = typestore()
    pose_cols = pose_columns(run)
    series: dict[str, tuple[str, Mapping[str, Any]]] = {WHEEL_CENTER: (POSE_STAMPED, pose_cols)}
    if run.fz is not None:
        series[MEASURED_FORCE] = (WRENCH_STAMPED, {'wrench.force.z': run.fz})
    lists: dict[str, list[Any]] = {}
    for topic, spec in (extra_topics or {}).items():
        if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[0], str):
            series[topic] = spec
        else:
            lists[topic] = list(spec)
    profile_msgs = [_profile_msg(store, p) for p in run.profiles]
    surface_msgs = [_surface_msg(store, sf) for sf in run.surfaces]
    if backend == 'fast':
        with BagWriter(path, layout, overwrite=overwrite, compression=compression) as w:
            for msg in profile_msgs:
                w.write_msg(ROAD_PROFILE, msg)
            for msg in surface_msgs:
                w.write_msg(ROAD_SURFACE, msg)
            default_log = int(stamps[0]) if len(stamps) else 0
            for topic, msgs in lists.items():
                for msg in msgs:
                    stamp = stamp_of(msg)
                    w.write_msg(topic, msg, log_time=default_log if stamp is None else stamp)
            w.write_series(stamps, series, frame_id=frame)
        return path
    # Other tools: build each message as a rosbags object (slow, for tests and fixtures).
    messages: list[tuple[str, int, Any]] = [(ROAD_PROFILE, stamp_of(m), m) for m in profile_msgs]
    messages += [(ROAD_SURFACE, stamp_of(m), m) for m in surface_msgs]
    for topic, msgs in lists.items():
        messages += [(topic, stamp_of(m) or 0, m) for m in msgs]
    ids = np.broadcast_to(np.asarray(frame, dtype=object), stamps.shape)
    for topic, (msgtype, columns) in series.items():
        for i, stamp in enumerate(stamps.tolist()):
            messages.append((topic, stamp, _msg_from_columns(store, msgtype, columns, i, stamp, ids[i])))
    messages.sort(key=lambda m: m[1])
    if backend == 'rosbags':
        _write_with_rosbags(path, layout, overwrite, messages, store)
    elif backend == 'mcap_ros2':
        _write_with_mcap_ros2(path, layout, overwrite, messages, store, compression)
    else:
        raise BagError(path, f"backend must be 'fast', 'rosbags' or 'mcap_ros2', not {backend!r}")
    return path


def pose_columns(run: Run) -> dict[str, Any]:
    """``wheel_center`` columns of a run (position x y z, the orientation when not the identity)."""
    cols: dict[str, Any] = {'pose.position.x': run.x, 'pose.position.y': run.y, 'pose.position.z': run.z}
    if run.orientation is not None:
        for i, a in enumerate('xyzw'):
            cols[f'pose.orientation.{a}'] = run.orientation[:, i]
    return cols


def profile_message(sample: ProfileSample, store: Any = None) -> Any:
    """A RoadProfile rosbags message from a :class:`ProfileSample` (for ``BagWriter.write_msg``)."""
    return _profile_msg(typestore() if store is None else store, sample)


def surface_message(sample: SurfaceSample, store: Any = None) -> Any:
    """A RoadSurface rosbags message from a :class:`SurfaceSample` (for ``BagWriter.write_msg``)."""
    return _surface_msg(typestore() if store is None else store, sample)


def _surface_msg(store: Any, sf: SurfaceSample) -> Any:
    sec, nsec = divmod(int(sf.stamp_ns), 1_000_000_000)
    return build_msg(
        store,
        ROAD_SURFACE_TYPE,
        {
            'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': sf.frame_id},
            'origin_x': float(sf.origin_x),
            'origin_y': float(sf.origin_y),
            'resolution_x': float(sf.resolution_x),
            'resolution_y': float(sf.resolution_y),
            'size_x': int(sf.size_x),
            'size_y': int(sf.size_y),
            'z': np.asarray(sf.z, dtype=np.float64),
        },
    )


def _profile_msg(store: Any, p: ProfileSample) -> Any:
    sec, nsec = divmod(int(p.stamp_ns), 1_000_000_000)
    return build_msg(
        store,
        ROAD_PROFILE_TYPE,
        {
            'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': p.frame_id},
            'x': np.asarray(p.x, dtype=np.float64),
            'z': np.asarray(p.z, dtype=np.float64),
        },
    )


def _msg_from_columns(store: Any, msgtype: str, columns: Mapping[str, Any], i: int, stamp: int, frame_id: str) -> Any:
    nested: dict[str, Any] = {}
    sec, nsec = divmod(stamp, 1_000_000_000)
    nested['header'] = {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': str(frame_id)}
    for p, v in columns.items():
        node = nested
        parts = p.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = float(v[i] if np.ndim(v) else v)
    return build_msg(store, msgtype, nested)


def _write_with_rosbags(
    path: Path, layout: str, overwrite: bool, messages: list[tuple[str, int, Any]], store: Any
) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    if resolve_layout(path, layout) != 'rosbag2':
        raise BagError(path, "backend 'rosbags' writes the rosbag2 layout only")
    out = AtomicOutput(path, True, overwrite)
    try:
        with Writer(out.tmp, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns: dict[str, Any] = {}
            for topic, stamp, msg in messages:
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msg.__msgtype__, typestore=store)
                writer.write(conns[topic], stamp, store.serialize_cdr(msg, msg.__msgtype__))
        # rosbags names the file after the (temporary) directory; give it the final name.
        inner = out.tmp / f'{out.tmp.name}.mcap'
        inner.rename(out.tmp / f'{path.name}.mcap')
        meta = out.tmp / 'metadata.yaml'
        meta.write_text(
            meta.read_text(encoding='utf-8').replace(f'{out.tmp.name}.mcap', f'{path.name}.mcap'), encoding='utf-8'
        )
        out.commit()
    except BaseException:
        out.abort()
        raise


def _to_plain(msg: Any) -> Any:
    if hasattr(msg, '__dataclass_fields__'):
        return {k: _to_plain(getattr(msg, k)) for k in msg.__dataclass_fields__ if k != '__msgtype__'}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [_to_plain(v) for v in msg]
    return msg


def _write_with_mcap_ros2(
    path: Path, layout: str, overwrite: bool, messages: list[tuple[str, int, Any]], store: Any, compression: str
) -> None:
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    if resolve_layout(path, layout) != 'mcap':
        raise BagError(path, "backend 'mcap_ros2' writes a bare .mcap only")
    ctype = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4, 'zstd': CompressionType.ZSTD}.get(compression)
    if ctype is None:
        raise BagError(path, f'unknown compression {compression!r}')
    out = AtomicOutput(path, False, overwrite)
    try:
        with open(out.tmp, 'xb') as fh:
            writer = Writer(fh, compression=ctype)
            schemas: dict[str, Any] = {}
            for topic, stamp, msg in messages:
                msgtype = msg.__msgtype__
                if msgtype not in schemas:
                    schemas[msgtype] = writer.register_msgdef(msgtype, store.generate_msgdef(msgtype, ros_version=2)[0])
                writer.write_message(topic, schemas[msgtype], _to_plain(msg), log_time=stamp, publish_time=stamp)
            writer.finish()
        out.commit()
    except BaseException:
        out.abort()
        raise
