"""Measurement and replay bags: ROS 2 bags in MCAP storage, read and written without ROS.

Layouts (CONTRACT.md, "Measurement bags"): a rosbag2 directory (``metadata.yaml`` plus one or
more ``.mcap`` files) or a single bare ``.mcap`` file; both are accepted everywhere.

Reading
    :func:`open_bag` scans the MCAP record stream itself (no summary or footer needed), so a
    bag cut short by a crash is read up to its last intact record with a warning, and
    ``strict=True`` turns that into an error. Message definitions come from the bag's own MCAP
    schemas (``ros2msg``/``ros2idl``, parsed by rosbags), so bags written by any tool read
    the same. Fixed-layout messages (PoseStamped, WrenchStamped, ...) are decoded column-wise
    with numpy straight from the CDR bytes; anything else goes through rosbags'
    ``deserialize_cdr`` one message at a time. :func:`read_run` builds a :class:`Run`.

    rosbags' own reader needs the MCAP footer (``File end magic is invalid.`` on any cut
    file) and the ``mcap`` package's readers raise on the first missing byte, so neither
    recovers a crashed recording; hence the record-level scan here.

Writing
    :class:`BagWriter` writes MCAP itself: CDR through rosbags' typestore serializer for
    single messages, and for series of fixed-size messages (the replay outputs) whole blocks
    of MCAP message records packed with numpy in one go, byte-identical to rosbags'
    serializer. It writes to a temporary sibling and renames on success, so no partial output
    is ever left. :func:`write_run` writes a measurement bag, also through rosbags' own
    Writer or ``mcap-ros2-support`` (``backend=``) to get bags "written by another tool".

Pairing policy (``read_run``): pose and force are paired by header stamp to 1 us. Samples
without a partner are dropped with a warning (``unpaired='drop'``, the default: a crash or a
lost message leaves a few), kept with ``fz = nan`` (``unpaired='nan'``, for replay, which
must see every pose), or an error (``unpaired='error'``, implied by ``strict=True``). If
fewer than half of the poses pair at all, that is an error in every mode: the stamps come
from different clocks and dropping would hide it.

All failures raise :class:`BagError` (a ``ValueError``) with a one-line message naming the
file and, where one is involved, the topic.
"""
from __future__ import annotations

import functools
import math
import os
import re
import shutil
import struct
import sys
import uuid
import warnings as _warnings
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from .errors import BagError, BagWarning

__all__ = [
    'BagError', 'BagWarning', 'Bag', 'TopicInfo', 'Run', 'ProfileSample', 'BagWriter',
    'open_bag', 'read_run', 'write_run', 'typestore', 'message_definitions',
    'pack_cdr', 'seconds_to_ns', 'profile_message', 'pose_columns',
    'WHEEL_CENTER', 'ROAD_PROFILE', 'ROAD_SURFACE', 'MEASURED_FORCE', 'EFFECTIVE_ROAD_PLANE',
    'VERTICAL_FORCE', 'CONTACT_FORCE', 'ENVELOPING_STATE', 'POSE_STAMPED', 'WRENCH_STAMPED',
    'ROAD_PROFILE_TYPE', 'ROAD_SURFACE_TYPE', 'EFFECTIVE_ROAD_PLANE_TYPE', 'ENVELOPING_STATE_TYPE',
    'PAIRING_TOLERANCE_NS',
]

from . import codec
from .names import (CONTACT_FORCE, CUSTOM_TYPES, DEFAULT_FRAME_ID, EFFECTIVE_ROAD_PLANE,
                    EFFECTIVE_ROAD_PLANE_TYPE, ENVELOPING_STATE, ENVELOPING_STATE_TYPE,
                    MEASURED_FORCE, MSG_PACKAGE, POSE_STAMPED, ROAD_PROFILE, ROAD_PROFILE_TYPE,
                    ROAD_SURFACE, ROAD_SURFACE_TYPE, VERTICAL_FORCE, WHEEL_CENTER, WRENCH_STAMPED)

PAIRING_TOLERANCE_NS = 1000          # pose/force pairing by header stamp, to 1 us
MIN_PAIRED_FRACTION = 0.5            # below this the stamps are from different clocks
LOAD_FRACTION = 0.05                 # load = mean force over the first 5 % of samples
DEFAULT_CHUNK_SIZE = 4 << 20
_MSG_PACKAGE = MSG_PACKAGE

# QoS written to the channel metadata and metadata.yaml so that `ros2 bag play` offers the
# contract's QoS (road_profile latched for late subscribers).
_QOS_DEFAULT = {'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
                'durability': 'volatile'}
_QOS_BY_TOPIC = {ROAD_PROFILE: {**_QOS_DEFAULT, 'depth': 1, 'durability': 'transient_local'}}


def seconds_to_ns(t: Any) -> np.ndarray:
    """Seconds (float array) to integer nanoseconds, rounded to the nearest ns."""
    return np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


# --------------------------------------------------------------------------------------
# Message types
# --------------------------------------------------------------------------------------
def _msg_dirs() -> list[Path]:
    dirs = [Path(__file__).resolve().parents[2] / _MSG_PACKAGE / 'msg']
    prefixes = [sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)]
    dirs += [Path(p) / 'share' / _MSG_PACKAGE / 'msg' for p in prefixes if p]
    return dirs


@functools.lru_cache(maxsize=1)
def message_definitions() -> dict[str, str]:
    """The project's ``.msg`` texts by full type name, read from ``tire_enveloping_msgs/msg``.

    Looked up in the source tree first, then under ``share/`` of the venv and of every
    ``AMENT_PREFIX_PATH`` entry (an installed message package).
    """
    for folder in _msg_dirs():
        files = {name: folder / f'{name}.msg' for name in CUSTOM_TYPES}
        if all(f.is_file() for f in files.values()):
            return {f'{_MSG_PACKAGE}/msg/{name}': f.read_text(encoding='utf-8')
                    for name, f in files.items()}
    looked = ', '.join(str(d) for d in _msg_dirs())
    raise BagError(None, f'cannot find the {_MSG_PACKAGE} .msg files (looked in {looked})')


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags typestore for writing: ROS 2 Jazzy's standard types plus the project's."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for name, text in message_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _nodetype() -> Any:
    from rosbags.interfaces import Nodetype
    return Nodetype


# --------------------------------------------------------------------------------------
# CDR layout of a message type from a typestore (the offsets themselves: codec.layout)
# --------------------------------------------------------------------------------------
_PRIMITIVES = codec.PRIMITIVES
_CDR_LE = codec.ENCAPSULATION
_PATH_RE = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?')


def _leaves(store: Any, msgtype: str, prefix: str = '') -> list[tuple[str, str]] | None:
    """(dotted path, ROS primitive, 'string' or '<primitive>[]') of every leaf in wire order.

    ``None`` when the message has a wstring, a sequence of strings or messages, or another
    part the column codec does not lay out (those go through rosbags message by message).
    """
    nodetype = _nodetype()
    out: list[tuple[str, str]] = []
    for name, (kind, spec) in store.fielddefs[msgtype][1]:
        path = f'{prefix}{name}'
        if kind == nodetype.BASE:
            typ = spec[0]
            if typ != 'string' and typ not in _PRIMITIVES:
                return None
            out.append((path, typ))
        elif kind == nodetype.NAME:
            sub = _leaves(store, spec, f'{path}.')
            if sub is None:
                return None
            out += sub
        elif kind == nodetype.ARRAY:
            (ekind, espec), length = spec
            for i in range(length):
                if ekind == nodetype.BASE:
                    if espec[0] != 'string' and espec[0] not in _PRIMITIVES:
                        return None
                    out.append((f'{path}[{i}]', espec[0]))
                elif ekind == nodetype.NAME:
                    sub = _leaves(store, espec, f'{path}[{i}].')
                    if sub is None:
                        return None
                    out += sub
                else:
                    return None
        elif kind == nodetype.SEQUENCE:
            (ekind, espec), _bound = spec
            if ekind != nodetype.BASE or espec[0] not in _PRIMITIVES or espec[0] == 'bool':
                return None
            out.append((path, f'{espec[0]}[]'))
        else:
            return None
    return out


# Non-zero defaults of the .msg files (rosbags' typestore does not keep defaults).
_FIELD_DEFAULTS = {('geometry_msgs/msg/Quaternion', 'w'): 1.0}


def _leaf_defaults(store: Any, msgtype: str, prefix: str = '') -> dict[str, float]:
    """Dotted path -> non-zero default value, for the scalars of a message."""
    nodetype = _nodetype()
    out = {}
    for name, (kind, spec) in store.fielddefs[msgtype][1]:
        if (msgtype, name) in _FIELD_DEFAULTS:
            out[f'{prefix}{name}'] = _FIELD_DEFAULTS[(msgtype, name)]
        elif kind == nodetype.NAME:
            out.update(_leaf_defaults(store, spec, f'{prefix}{name}.'))
    return out


_layout_of_message = codec.layout_of_message


def _sequence_counts(leaves: list[tuple[str, str]], columns: Mapping[str, Any]) -> dict[str, int]:
    """Element count of every sequence leaf from its column (last axis), 0 when not given."""
    return {p: (int(np.shape(columns[p])[-1]) if p in columns and np.ndim(columns[p]) else 0)
            for p, t in leaves if t.endswith('[]')}


class _Packer:
    """CDR bytes of one message type with given strings and sequence counts, as a template."""

    def __init__(self, store: Any, msgtype: str, strings: Mapping[str, str] | None = None, *,
                 frame_id: str | None = None, counts: Mapping[str, int] | None = None) -> None:
        if msgtype not in store.fielddefs:
            raise BagError(None, f'unknown message type {msgtype}')
        leaves = _leaves(store, msgtype)
        if leaves is None:
            raise BagError(None, f'{msgtype} is not a message of scalars, strings and numeric '
                                 'sequences; write it message by message')
        strings = dict(strings or {})
        if frame_id is not None and any(p == 'header.frame_id' for p, _ in leaves):
            strings.setdefault('header.frame_id', frame_id)
        encoded = {path: strings.get(path, '').encode('utf-8') + b'\x00'
                   for path, typ in leaves if typ == 'string'}
        unknown = set(strings) - set(encoded)
        if unknown:
            raise BagError(None, f'{msgtype} has no string field {sorted(unknown)[0]!r}')
        counts = dict(counts or {})
        lengths = [len(encoded[p]) if t == 'string' else counts.get(p, 0)
                   for p, t in leaves if t == 'string' or t.endswith('[]')]
        self.msgtype = msgtype
        self.leaves = leaves
        self.layout = codec.layout(leaves, lengths)
        self.template = codec.template(self.layout, encoded, _leaf_defaults(store, msgtype))
        self.has_stamp = 'header.stamp.sec' in self.layout.fields


def pack_cdr(msgtype: str, columns: Mapping[str, Any], *, stamps_ns: Any = None,
             frame_id: str = DEFAULT_FRAME_ID, strings: Mapping[str, str] | None = None,
             store: Any = None) -> np.ndarray:
    """Serialize n messages at once: an (n, size) uint8 array of CDR messages.

    ``columns`` maps dotted field paths (``'wrench.force.z'``, ``'x'``) to arrays of length
    n or scalars, and a sequence (``'row_heights'``) to an ``(n, k)`` array or one ``(k,)``
    sequence for all (k fixed per call); fields not given get the .msg default (0, an empty
    sequence; a quaternion's w is 1). ``stamps_ns`` (int ns) fills ``header.stamp``,
    ``frame_id`` fills ``header.frame_id``. Row i equals rosbags' ``serialize_cdr`` of the
    same message byte for byte.
    """
    store = typestore() if store is None else store
    leaves = _leaves(store, msgtype) if msgtype in store.fielddefs else []
    packer = _Packer(store, msgtype, strings, frame_id=frame_id,
                     counts=_sequence_counts(leaves or [], columns))
    n = _series_length(msgtype, columns, stamps_ns, packer.layout)
    out = np.empty((n, packer.layout.size), dtype=np.uint8)
    out[:] = np.frombuffer(packer.template, dtype=np.uint8)
    spec = codec.record_dtype(packer.layout)
    names, formats, offsets = (list(v) for v in zip(*spec)) if spec else ([], [], [])
    view = out.view(np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                              'itemsize': packer.layout.size})).reshape(n)
    _fill_columns(view, '', packer, columns, stamps_ns)
    return out


def _series_length(msgtype: str, columns: Mapping[str, Any], stamps_ns: Any,
                   lay: codec.Layout | None = None) -> int:
    n = None
    if stamps_ns is not None:
        n = np.shape(stamps_ns)[0]
    for path, value in columns.items():
        shape = np.shape(value)
        if lay is not None and path in lay.sequences and len(shape) < 2:
            continue            # one sequence for every message
        if shape:
            if n is not None and shape[0] != n:
                raise BagError(None, f'{msgtype}: column {path!r} has {shape[0]} values, expected {n}')
            n = shape[0]
    return 1 if n is None else n


def _check_stamps(stamps: Any, what: str) -> np.ndarray:
    arr = np.asarray(stamps)
    if arr.dtype.kind not in 'iu':
        raise BagError(None, f'{what} must be integer nanoseconds, not {arr.dtype} '
                             '(convert seconds with seconds_to_ns)')
    arr = arr.astype(np.int64, copy=False)
    if arr.size and int(arr.min()) < 0:
        raise BagError(None, f'{what} must not be negative (got {int(arr.min())} ns)')
    return arr


def _fill_columns(view: np.ndarray, prefix: str, packer: _Packer, columns: Mapping[str, Any],
                  stamps_ns: Any) -> None:
    lay = packer.layout
    fields = lay.fields
    for path, value in columns.items():
        if path in lay.sequences:
            if lay.sequences[path][3]:
                view[prefix + path] = value
            continue
        if path not in fields:
            if path in lay.strings:
                raise BagError(None, f'{packer.msgtype}: string field {path!r} is set per series '
                                     '(frame_id= / strings=), not as a column')
            valid = ', '.join([*fields, *lay.sequences])
            raise BagError(None, f'{packer.msgtype} has no numeric field {path!r} (fields: {valid})')
        view[prefix + path] = value
    if stamps_ns is not None:
        if not packer.has_stamp:
            raise BagError(None, f'{packer.msgtype} has no header.stamp to fill')
        stamps = _check_stamps(stamps_ns, f'{packer.msgtype} stamps')
        sec, nsec = np.divmod(stamps, 1_000_000_000)
        if sec.size and int(sec.max()) > 2**31 - 1:
            raise BagError(None, f'{packer.msgtype}: stamp beyond 2038 does not fit header.stamp.sec')
        view[prefix + 'header.stamp.sec'] = sec
        view[prefix + 'header.stamp.nanosec'] = nsec


# --------------------------------------------------------------------------------------
# MCAP records (https://mcap.dev/spec)
# --------------------------------------------------------------------------------------
MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x07, 0x08, 0x0B
OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0C, 0x0D, 0x0E, 0x0F
_MSG_HEADER = 31        # opcode(1) length(8) channel(2) sequence(4) log_time(8) publish_time(8)

_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')


def _str(s: str) -> bytes:
    b = s.encode('utf-8')
    return _U32.pack(len(b)) + b


def _map(d: Mapping[str, str]) -> bytes:
    body = b''.join(_str(k) + _str(v) for k, v in d.items())
    return _U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return bytes((op,)) + _U64.pack(len(body)) + body


class _McapSink:
    """Streams an MCAP file: chunked messages, message indexes, full summary, footer."""

    def __init__(self, fileobj: Any, *, chunk_size: int, compression: str, library: str) -> None:
        if compression not in ('none', 'zstd', 'lz4'):
            raise BagError(None, f"compression must be 'none', 'zstd' or 'lz4', not {compression!r}")
        self.f = fileobj
        self.chunk_size = int(chunk_size)
        self.compression = '' if compression == 'none' else compression
        self.offset = 0
        self._crc: int | None = None      # running CRC of the summary section
        self._write(MAGIC + _record(OP_HEADER, _str('ros2') + _str(library)))
        self.schema_records: list[bytes] = []
        self.channel_records: list[bytes] = []
        self.chunk_indexes: list[bytes] = []
        self.counts: dict[int, int] = {}
        self.start_time = 2**64 - 1
        self.end_time = 0
        self.metadata: list[tuple[str, dict[str, str]]] = []
        self._new_chunk()

    def _write(self, data: bytes | bytearray | memoryview) -> None:
        self.f.write(data)
        self.offset += len(data)
        if self._crc is not None:
            self._crc = zlib.crc32(data, self._crc)

    def _new_chunk(self) -> None:
        self.chunk = bytearray()
        self.chunk_index: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        self.chunk_start = 2**64 - 1
        self.chunk_end = 0

    def add_schema(self, schema_id: int, name: str, encoding: str, data: str) -> None:
        body = _U16.pack(schema_id) + _str(name) + _str(encoding) + _str(data)
        self.schema_records.append(_record(OP_SCHEMA, body))
        self._write(self.schema_records[-1])

    def add_channel(self, channel_id: int, schema_id: int, topic: str, metadata: Mapping[str, str]) -> None:
        body = _U16.pack(channel_id) + _U16.pack(schema_id) + _str(topic) + _str('cdr') + _map(metadata)
        self.channel_records.append(_record(OP_CHANNEL, body))
        self.counts[channel_id] = 0
        self._write(self.channel_records[-1])

    def add_records(self, block: bytes | bytearray | memoryview | np.ndarray,
                    index: Sequence[tuple[int, np.ndarray, np.ndarray]]) -> None:
        """Append message records; ``index`` holds (channel, log_times, offsets in block)."""
        base = len(self.chunk)
        self.chunk += memoryview(block).cast('B') if isinstance(block, np.ndarray) else block
        for cid, logs, offs in index:
            if not len(logs):
                continue
            self.chunk_index.setdefault(cid, []).append((logs, offs + base))
            self.counts[cid] += len(logs)
            lo, hi = int(logs.min()), int(logs.max())
            self.chunk_start = min(self.chunk_start, lo)
            self.chunk_end = max(self.chunk_end, hi)
        if len(self.chunk) >= self.chunk_size:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        if not self.chunk:
            return
        raw = bytes(self.chunk)
        if self.compression == 'zstd':
            from backports import zstd
            data = zstd.compress(raw)
        elif self.compression == 'lz4':
            from lz4.frame import compress
            data = compress(raw)
        else:
            data = raw
        head = struct.pack('<QQQI', self.chunk_start, self.chunk_end, len(raw), zlib.crc32(raw))
        body_len = len(head) + 4 + len(self.compression) + 8 + len(data)
        chunk_start_offset = self.offset
        self._write(bytes((OP_CHUNK,)) + _U64.pack(body_len) + head + _str(self.compression)
                    + _U64.pack(len(data)))
        self._write(data)
        chunk_length = self.offset - chunk_start_offset
        index_offsets = []
        for cid, parts in sorted(self.chunk_index.items()):
            logs = np.concatenate([p[0] for p in parts]).astype('<u8')
            offs = np.concatenate([p[1] for p in parts]).astype('<u8')
            if len(logs) > 1 and np.any(logs[1:] < logs[:-1]):
                order = np.argsort(logs, kind='stable')
                logs, offs = logs[order], offs[order]
            pairs = np.empty((len(logs), 2), dtype='<u8')
            pairs[:, 0] = logs
            pairs[:, 1] = offs
            index_offsets.append((cid, self.offset))
            self._write(_record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(pairs.nbytes)
                                + pairs.tobytes()))
        index_length = self.offset - chunk_start_offset - chunk_length
        offsets_map = b''.join(_U16.pack(c) + _U64.pack(o) for c, o in index_offsets)
        self.chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack(
            '<QQQQ', self.chunk_start, self.chunk_end, chunk_start_offset, chunk_length)
            + _U32.pack(len(offsets_map)) + offsets_map + _U64.pack(index_length)
            + _str(self.compression) + struct.pack('<QQ', len(data), len(raw))))
        self.start_time = min(self.start_time, self.chunk_start)
        self.end_time = max(self.end_time, self.chunk_end)
        self._new_chunk()

    def finish(self) -> None:
        self.flush_chunk()
        metadata_indexes = []
        for name, meta in self.metadata:
            start = self.offset
            self._write(_record(OP_METADATA, _str(name) + _map(meta)))
            metadata_indexes.append(_record(OP_METADATA_INDEX, struct.pack(
                '<QQ', start, self.offset - start) + _str(name)))
        self._write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = self.offset
        self._crc = 0
        groups = []
        count = sum(self.counts.values())
        stats = (struct.pack('<QHIIII', count, len(self.schema_records), len(self.channel_records),
                             0, len(self.metadata), len(self.chunk_indexes))
                 + struct.pack('<QQ', self.start_time if count else 0, self.end_time if count else 0))
        cmap = b''.join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(self.counts.items()))
        stats += _U32.pack(len(cmap)) + cmap
        for op, records in ((OP_SCHEMA, self.schema_records), (OP_CHANNEL, self.channel_records),
                            (OP_STATISTICS, [_record(OP_STATISTICS, stats)]),
                            (OP_CHUNK_INDEX, self.chunk_indexes),
                            (OP_METADATA_INDEX, metadata_indexes)):
            if records:
                start = self.offset
                self._write(b''.join(records))
                groups.append(_record(OP_SUMMARY_OFFSET, struct.pack('<BQQ', op, start,
                                                                     self.offset - start)))
        summary_offset_start = self.offset
        self._write(b''.join(groups))
        footer_head = bytes((OP_FOOTER,)) + _U64.pack(20) + struct.pack(
            '<QQ', summary_start, summary_offset_start)
        # summary_crc covers the summary through the footer's summary_offset_start field.
        self._write(footer_head)
        crc, self._crc = self._crc, None
        self._write(_U32.pack(crc) + MAGIC)


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------
class _AtomicOutput:
    """A temporary sibling of ``final`` that replaces it on commit and vanishes on abort."""

    def __init__(self, final: Path, is_dir: bool, overwrite: bool) -> None:
        self.final = final
        self.is_dir = is_dir
        if final.exists() or final.is_symlink():
            if not overwrite:
                raise BagError(final, 'exists already (pass overwrite=True / --overwrite to replace it)')
            if final.is_dir() and not _looks_like_bag_dir(final):
                raise BagError(final, 'is a directory that is not a bag; refusing to replace it')
        if not final.parent.is_dir():
            raise BagError(final, f'parent directory {final.parent} does not exist')
        self.tmp = final.parent / f'.{final.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}'

    def abort(self) -> None:
        if self.tmp.is_dir():
            shutil.rmtree(self.tmp, ignore_errors=True)
        elif self.tmp.exists():
            self.tmp.unlink()

    def commit(self) -> None:
        final = self.final
        if not (final.exists() or final.is_symlink()):
            self.tmp.rename(final)
            return
        # Replace: move the old one aside, move the new one in, then delete the old one.
        trash = final.parent / f'.{final.name}.old-{uuid.uuid4().hex[:8]}'
        final.rename(trash)
        try:
            self.tmp.rename(final)
        except BaseException:
            trash.rename(final)
            raise
        if trash.is_dir() and not trash.is_symlink():
            shutil.rmtree(trash, ignore_errors=True)
        else:
            trash.unlink()


def _looks_like_bag_dir(path: Path) -> bool:
    return (path / 'metadata.yaml').is_file() or any(path.glob('*.mcap')) or not any(path.iterdir())


def _resolve_layout(path: Path, layout: str) -> str:
    if layout == 'auto':
        return 'mcap' if path.suffix == '.mcap' else 'rosbag2'
    if layout not in ('rosbag2', 'mcap'):
        raise BagError(path, f"layout must be 'rosbag2', 'mcap' or 'auto', not {layout!r}")
    return layout


def _qos_for(topic: str) -> list[dict[str, Any]]:
    q = _QOS_BY_TOPIC.get(topic, _QOS_DEFAULT)
    return [{**q, 'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
             'liveliness': 'automatic', 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
             'avoid_ros_namespace_conventions': False}]


class _Series(NamedTuple):
    cid: int
    packer: _Packer
    columns: Mapping[str, Any]


class BagWriter:
    """Writes a ROS 2 bag (MCAP storage); nothing appears at ``path`` unless it completes.

    ``layout``: ``'rosbag2'`` (a directory with ``metadata.yaml`` and ``<name>_0.mcap``),
    ``'mcap'`` (one bare file) or ``'auto'`` (``'mcap'`` when the path ends in ``.mcap``).
    An existing ``path`` is an error unless ``overwrite=True``. Topics must be absolute;
    types are the contract's (any type known to :func:`typestore`). Use as a context
    manager; an exception inside the block deletes the temporary output.

    Three ways to write: :meth:`write` (fields by name), :meth:`write_msg` (a rosbags message
    object), :meth:`write_series` (n messages on one or more topics at once from numpy
    columns, the fast path). Message log times default to the header stamps.
    """

    def __init__(self, path: str | Path, layout: str = 'auto', *, overwrite: bool = False,
                 compression: str = 'none', chunk_size: int = DEFAULT_CHUNK_SIZE,
                 store: Any = None) -> None:
        self.path = Path(path)
        self.layout = _resolve_layout(self.path, layout)
        self.store = typestore() if store is None else store
        self._out = _AtomicOutput(self.path, self.layout == 'rosbag2', overwrite)
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, tuple[int, str]] = {}
        self._packers: dict[tuple[Any, ...], _Packer] = {}
        self._leaves: dict[str, list[tuple[str, str]] | None] = {}
        self._done = False
        try:
            if self.layout == 'rosbag2':
                self._out.tmp.mkdir()
                self._file = self._out.tmp / f'{self.path.name}_0.mcap'
            else:
                self._file = self._out.tmp
            from .. import __version__
            self._fh = open(self._file, 'xb')  # noqa: SIM115 - closed in close/abort
            self._sink = _McapSink(self._fh, chunk_size=chunk_size, compression=compression,
                                   library=f'tire_enveloping {__version__}')
        except BaseException:
            self._out.abort()
            raise

    # -- topics -------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str) -> int:
        """Declare a topic (done implicitly by the first write); returns its channel id."""
        known = self._topics.get(topic)
        if known is not None:
            if known[1] != msgtype:
                raise BagError(self.path, f'has type {known[1]}, not {msgtype}', topic=topic)
            return known[0]
        if not topic.startswith('/') or topic.endswith('/') or '//' in topic:
            raise BagError(self.path, 'writers use absolute topic names like /wheel_center',
                           topic=topic)
        if msgtype not in self.store.fielddefs:
            raise BagError(self.path, f'unknown message type {msgtype}', topic=topic)
        if msgtype not in self._schemas:
            sid = len(self._schemas) + 1
            msgdef, _ = self.store.generate_msgdef(msgtype, ros_version=2)
            self._sink.add_schema(sid, msgtype, 'ros2msg', msgdef)
            self._schemas[msgtype] = sid
        cid = len(self._topics) + 1
        meta = {'offered_qos_profiles': yaml.safe_dump(_qos_for(topic), sort_keys=False).strip(),
                'topic_type_hash': self.store.hash_rihs01(msgtype)}
        self._sink.add_channel(cid, self._schemas[msgtype], topic, meta)
        self._topics[topic] = (cid, msgtype)
        return cid

    # -- single messages ----------------------------------------------------------------
    def write_raw(self, topic: str, msgtype: str, log_time: int, data: bytes) -> None:
        """Write one already-serialized CDR message."""
        cid = self.add_topic(topic, msgtype)
        log = int(_check_stamps(np.asarray([log_time]), 'log_time')[0])
        seq = self._sink.counts[cid] & 0xFFFFFFFF
        rec = (bytes((OP_MESSAGE,)) + _U64.pack(22 + len(data)) + _U16.pack(cid) + _U32.pack(seq)
               + _U64.pack(log) + _U64.pack(log) + bytes(data))
        self._sink.add_records(rec, [(cid, np.array([log], dtype=np.int64), np.zeros(1, np.int64))])

    def write_msg(self, topic: str, msg: Any, *, log_time: int | None = None) -> None:
        """Write a rosbags message object (its type must be known to the typestore)."""
        msgtype = msg.__msgtype__
        try:
            data = self.store.serialize_cdr(msg, msgtype)
        except Exception as exc:  # rosbags raises several types for malformed objects
            raise BagError(self.path, f'cannot serialize {msgtype}: {exc}', topic=topic) from None
        if log_time is None:
            log_time = _stamp_of(msg)
            if log_time is None:
                raise BagError(self.path, f'{msgtype} has no header; pass log_time', topic=topic)
        self.write_raw(topic, msgtype, log_time, data)

    def write(self, topic: str, msgtype: str, stamp: int, frame_id: str = DEFAULT_FRAME_ID, *,
              log_time: int | None = None, **fields: Any) -> None:
        """Write one message from its top-level fields; ``header`` comes from stamp [ns] and frame_id.

        Nested messages may be given as dicts (``pose={'position': {'x': 1.0}}``) or rosbags
        objects; fields not given get the .msg defaults (zero / empty; a quaternion's w is 1).
        """
        stamp = int(_check_stamps(np.asarray([stamp]), 'stamp')[0])
        if msgtype not in self.store.fielddefs:
            raise BagError(self.path, f'unknown message type {msgtype}', topic=topic)
        names = [n for n, _ in self.store.fielddefs[msgtype][1]]
        if 'header' in names and 'header' not in fields:
            sec, nsec = divmod(stamp, 1_000_000_000)
            fields['header'] = {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': frame_id}
        try:
            msg = _build_msg(self.store, msgtype, fields)
        except (TypeError, ValueError, KeyError) as exc:
            raise BagError(self.path, f'cannot build {msgtype}: {exc}', topic=topic) from None
        self.write_msg(topic, msg, log_time=stamp if log_time is None else log_time)

    # -- series (fast path) -------------------------------------------------------------
    def write_series(self, stamps_ns: Any, topics: Mapping[str, tuple[str, Mapping[str, Any]]], *,
                     frame_id: str | Sequence[str] = DEFAULT_FRAME_ID, log_times: Any = None) -> None:
        """Write n messages on each topic, interleaved by sample: sample i of every topic, then i+1.

        ``topics`` maps topic -> (msgtype, columns); columns map dotted field paths to arrays of
        length n (or scalars); unset fields get the .msg default (0; a quaternion's w is 1).
        Header stamps come from ``stamps_ns`` (int ns, also the log times unless ``log_times``
        is given), frame ids from ``frame_id`` (one string, or one per sample). Fixed-size
        types only (all but RoadProfile here).
        """
        stamps = _check_stamps(stamps_ns, 'stamps_ns')
        logs = stamps if log_times is None else _check_stamps(log_times, 'log_times')
        n = len(stamps)
        if len(logs) != n:
            raise BagError(self.path, f'log_times has {len(logs)} values, stamps_ns {n}')
        if n == 0 or not topics:
            for topic, (msgtype, _cols) in topics.items():
                self.add_topic(topic, msgtype)
            return
        if not isinstance(frame_id, str):
            ids = np.asarray(frame_id, dtype=object)
            if len(ids) != n:
                raise BagError(self.path, f'frame_id has {len(ids)} values, stamps_ns {n}')
            cuts = np.flatnonzero(ids[1:] != ids[:-1]) + 1
            bounds = [0, *cuts.tolist(), n]
            for a, b in zip(bounds[:-1], bounds[1:]):
                sub = {t: (m, {k: (v[a:b] if self._per_message(m, k, v) else v) for k, v in c.items()})
                       for t, (m, c) in topics.items()}
                self.write_series(stamps[a:b], sub, frame_id=str(ids[a]), log_times=logs[a:b])
            return
        series = []
        for topic, (msgtype, columns) in topics.items():
            cid = self.add_topic(topic, msgtype)
            counts = _sequence_counts(self._leaves_of(msgtype) or [], columns)
            key = (msgtype, frame_id, topic, tuple(sorted(counts.items())))
            packer = self._packers.get(key)
            if packer is None:
                try:
                    packer = self._packers[key] = _Packer(self.store, msgtype, frame_id=frame_id,
                                                          counts=counts)
                except BagError as exc:
                    raise BagError(self.path, str(exc), topic=topic) from None
            for path, value in columns.items():
                if self._per_message(msgtype, path, value) and len(value) != n:
                    raise BagError(self.path, f'column {path!r} has {len(value)} values, '
                                              f'stamps_ns {n}', topic=topic)
            series.append(_Series(cid, packer, columns))
        # One structured record group per sample: [record topic 1][record topic 2]...
        names, formats, offsets = [], [], []
        template = bytearray()
        rec_offsets = []
        for k, s in enumerate(series):
            base = len(template)
            rec_offsets.append(base)
            size = s.packer.layout.size
            template += (bytes((OP_MESSAGE,)) + _U64.pack(22 + size) + _U16.pack(s.cid)
                         + bytes(20) + s.packer.template)
            for name, fmt, off in ((f'{k}:seq', '<u4', 11), (f'{k}:log', '<u8', 15),
                                   (f'{k}:pub', '<u8', 23)):
                names.append(name)
                formats.append(fmt)
                offsets.append(base + off)
            for name, fmt, off in codec.record_dtype(s.packer.layout, prefix=f'{k}:',
                                                     base=base + _MSG_HEADER):
                names.append(name)
                formats.append(fmt)
                offsets.append(off)
        group = len(template)
        dtype = np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': group})
        per_chunk = max(1, self._sink.chunk_size // group)
        tmpl = np.frombuffer(bytes(template), dtype=np.uint8)
        start = 0
        while start < n:
            room = max(1, (self._sink.chunk_size - len(self._sink.chunk)) // group)
            stop = min(n, start + min(room, per_chunk))
            m = stop - start
            block = np.empty((m, group), dtype=np.uint8)
            block[:] = tmpl
            view = block.view(dtype).reshape(m)
            index = []
            for k, s in enumerate(series):
                first = self._sink.counts[s.cid]
                view[f'{k}:seq'] = (np.arange(first, first + m) & 0xFFFFFFFF).astype(np.uint32)
                view[f'{k}:log'] = logs[start:stop]
                view[f'{k}:pub'] = logs[start:stop]
                cols = {p: (v[start:stop] if self._per_message(s.packer.msgtype, p, v) else v)
                        for p, v in s.columns.items()}
                try:
                    _fill_columns(view, f'{k}:', s.packer, cols, stamps[start:stop]
                                  if s.packer.has_stamp else None)
                except BagError as exc:
                    raise BagError(self.path, str(exc), topic=self._topic_of(s.cid)) from None
                index.append((s.cid, logs[start:stop],
                              np.arange(m, dtype=np.int64) * group + rec_offsets[k]))
            self._sink.add_records(block, index)
            start = stop

    def _leaves_of(self, msgtype: str) -> list[tuple[str, str]] | None:
        if msgtype not in self._leaves:
            self._leaves[msgtype] = (_leaves(self.store, msgtype) if msgtype in self.store.fielddefs
                                     else None)
        return self._leaves[msgtype]

    def _per_message(self, msgtype: str, path: str, value: Any) -> bool:
        """Whether a column holds one value per message (a 1-D sequence column is one
        sequence for all of them)."""
        ndim = np.ndim(value)
        if not ndim:
            return False
        if ndim == 1:
            leaves = self._leaves_of(msgtype) or []
            return not any(p == path and t.endswith('[]') for p, t in leaves)
        return True

    def _topic_of(self, cid: int) -> str:
        return next(t for t, (c, _m) in self._topics.items() if c == cid)

    # -- finishing ----------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(self._sink.counts.values())

    def close(self) -> Path:
        """Finish the file(s) and move them to ``path``; returns ``path``."""
        if self._done:
            return self.path
        try:
            if self.layout == 'rosbag2':
                meta = self._metadata()
                self._sink.metadata.append(('rosbag2', {'serialized_metadata': yaml.safe_dump(
                    meta['rosbag2_bagfile_information'], sort_keys=False)}))
            self._sink.finish()
            self._fh.close()
            if self.layout == 'rosbag2':
                (self._out.tmp / 'metadata.yaml').write_text(
                    yaml.safe_dump(meta, sort_keys=False), encoding='utf-8')
            self._out.commit()
        except BaseException:
            self.abort()
            raise
        self._done = True
        return self.path

    def abort(self) -> None:
        """Discard everything written; ``path`` is left as it was."""
        self._done = True
        try:
            self._fh.close()
        finally:
            self._out.abort()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def _metadata(self) -> dict[str, Any]:
        sink = self._sink
        count = sum(sink.counts.values())
        start = min(sink.start_time, sink.chunk_start) if count else 0
        end = max(sink.end_time, sink.chunk_end) if count else 0
        duration = end - start if count else 0
        topics = [{'topic_metadata': {'name': topic, 'type': msgtype, 'serialization_format': 'cdr',
                                      'offered_qos_profiles': _qos_for(topic),
                                      'type_description_hash': self.store.hash_rihs01(msgtype)},
                   'message_count': sink.counts[cid]}
                  for topic, (cid, msgtype) in self._topics.items()]
        info = {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': topics,
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self._file.name],
            'files': [{'path': self._file.name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': None,
            'ros_distro': 'jazzy',
        }
        return {'rosbag2_bagfile_information': info}


def _stamp_of(msg: Any) -> int | None:
    header = getattr(msg, 'header', None)
    stamp = getattr(header, 'stamp', None)
    if stamp is None:
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _default_value(store: Any, kind: Any, spec: Any) -> Any:
    nodetype = _nodetype()
    if kind == nodetype.BASE:
        typ = spec[0]
        if typ == 'string':
            return ''
        if typ == 'bool':
            return False
        return 0.0 if typ.startswith('float') else 0
    if kind == nodetype.NAME:
        return _build_msg(store, spec, {})
    (ekind, espec), length = spec
    if ekind == nodetype.BASE and espec[0] in _PRIMITIVES and espec[0] not in ('bool',):
        return np.zeros(length if kind == nodetype.ARRAY else 0, dtype=_PRIMITIVES[espec[0]][0])
    return [_default_value(store, ekind, espec) for _ in range(length if kind == nodetype.ARRAY else 0)]


def _build_msg(store: Any, msgtype: str, values: Mapping[str, Any]) -> Any:
    nodetype = _nodetype()
    fielddefs = store.fielddefs[msgtype][1]
    unknown = set(values) - {n for n, _ in fielddefs}
    if unknown:
        raise KeyError(f'{msgtype} has no field {sorted(unknown)[0]!r}')
    kwargs = {}
    for name, (kind, spec) in fielddefs:
        if name not in values:
            kwargs[name] = _FIELD_DEFAULTS.get((msgtype, name), _default_value(store, kind, spec))
            continue
        value = values[name]
        if kind == nodetype.NAME and isinstance(value, Mapping):
            value = _build_msg(store, spec, value)
        elif kind in (nodetype.ARRAY, nodetype.SEQUENCE):
            (ekind, espec), _n = spec
            if ekind == nodetype.BASE and espec[0] in _PRIMITIVES and espec[0] != 'bool':
                value = np.asarray(value, dtype=_PRIMITIVES[espec[0]][0])
        kwargs[name] = value
    return store.types[msgtype](**kwargs)


# --------------------------------------------------------------------------------------
# Reading: record-level MCAP scan
# --------------------------------------------------------------------------------------
class _Schema(NamedTuple):
    name: str
    encoding: str
    data: str


class _Channel(NamedTuple):
    topic: str
    schema_id: int
    encoding: str


class _Segment(NamedTuple):
    buf: np.ndarray          # uint8 view of a file or a decompressed chunk
    starts: np.ndarray       # int64 offsets of message records in buf


class _FileScan:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.segments: list[_Segment] = []
        self.damage: str | None = None       # why reading stopped early
        self.summary_missing = False


def _decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    if compression == '':
        return bytes(data)
    if compression == 'zstd':
        from backports import zstd
        return zstd.decompress(bytes(data))
    if compression == 'lz4':
        from lz4.frame import decompress
        return decompress(bytes(data))
    raise ValueError(f'unsupported chunk compression {compression!r}')


def _decompress_partial(compression: str, data: bytes) -> bytes:
    """As much of a cut compressed chunk as can be decoded (b'' if nothing)."""
    try:
        if compression == 'zstd':
            from backports import zstd
            return zstd.ZstdDecompressor().decompress(data)
        if compression == 'lz4':
            from lz4.frame import LZ4FrameDecompressor
            return LZ4FrameDecompressor().decompress(data)
    except Exception:  # noqa: BLE001 - a damaged tail yields nothing, the caller warns
        return b''
    return data


def _parse_schema(buf: bytes, pos: int, end: int) -> tuple[int, _Schema]:
    (sid,) = _U16.unpack_from(buf, pos)
    pos += 2
    parts = []
    for _ in range(3):
        (n,) = _U32.unpack_from(buf, pos)
        if pos + 4 + n > end:
            raise struct.error('schema string beyond record')
        parts.append(bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'))
        pos += 4 + n
    return sid, _Schema(*parts)


def _parse_channel(buf: bytes, pos: int, end: int) -> tuple[int, _Channel]:
    cid, sid = struct.unpack_from('<HH', buf, pos)
    pos += 4
    parts = []
    for _ in range(2):
        (n,) = _U32.unpack_from(buf, pos)
        if pos + 4 + n > end:
            raise struct.error('channel string beyond record')
        parts.append(bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'))
        pos += 4 + n
    return cid, _Channel(parts[0], sid, parts[1])


_CHUNK_CUT = 'chunk cut'


def _walk(scan: _FileScan, buf: Any, pos: int, end: int, starts: list[int]) -> str | None:
    """Walk the records inside a chunk, buf[pos:end]; returns a reason if it is damaged.

    Message records are only noted (their offsets appended to ``starts``); they are decoded
    later, column-wise. Schema and channel records (some writers put them in chunks) are
    parsed. Reaching ``end`` inside a record, or opcode 0, is damage.
    """
    unpack = _U64.unpack_from
    append = starts.append
    while pos < end:
        if pos + 9 > end:
            return f'record header cut at byte {pos}'
        op = buf[pos]
        (ln,) = unpack(buf, pos + 1)
        nxt = pos + 9 + ln
        if nxt > end:
            return f'record (opcode 0x{op:02x}) cut at byte {pos}'
        if op == OP_MESSAGE:
            if ln < 22:
                return f'bad message record at byte {pos}'
            append(pos)
        elif op == 0:
            return f'invalid record (opcode 0) at byte {pos}'
        elif op in (OP_SCHEMA, OP_CHANNEL):
            reason = _parse_definition(scan, buf, op, pos, nxt)
            if reason:
                return reason
        pos = nxt
    return None


def _parse_definition(scan: _FileScan, buf: Any, op: int, pos: int, nxt: int) -> str | None:
    try:
        if op == OP_SCHEMA:
            sid, schema = _parse_schema(buf, pos + 9, nxt)
            scan.schemas[sid] = schema
        else:
            cid, channel = _parse_channel(buf, pos + 9, nxt)
            scan.channels[cid] = channel
    except (struct.error, UnicodeDecodeError):
        return f'bad {"schema" if op == OP_SCHEMA else "channel"} record at byte {pos}'
    return None


class _PendingChunk:
    """A decoded chunk whose messages are located by the message indexes that follow it."""

    def __init__(self, raw: Any, start: int, end: int, offset: int) -> None:
        self.raw, self.start, self.end, self.offset = raw, start, end, offset
        self.indexes: list[tuple[int, np.ndarray]] = []

    def finish(self, scan: _FileScan) -> str | None:
        starts = self._indexed_starts()
        if starts is None:   # no (usable) index: walk the records
            found: list[int] = []
            reason = _walk(scan, self.raw, self.start, self.end, found)
            if reason:
                return f'inside the chunk at byte {self.offset}: {reason}'
            starts = np.asarray(found, dtype=np.int64)
        if len(starts):
            scan.segments.append(_Segment(np.frombuffer(self.raw, dtype=np.uint8), starts))
        return None

    def _indexed_starts(self) -> np.ndarray | None:
        """Record offsets from the message indexes, if they cover the chunk exactly."""
        if not self.indexes:
            return None
        offs = np.concatenate([o for _c, o in self.indexes]).astype(np.int64)
        cids = np.concatenate([np.full(len(o), c, dtype=np.int64) for c, o in self.indexes])
        order = np.argsort(offs, kind='stable')
        offs, cids = offs[order] + self.start, cids[order]
        size = self.end - self.start
        if not len(offs) or offs[0] != self.start or offs[-1] + _MSG_HEADER > self.end:
            return None
        buf = np.frombuffer(self.raw, dtype=np.uint8)
        ops = buf[offs]
        lens = _gather_as(buf, offs + 1, '<u8').astype(np.int64)
        ends = offs + 9 + lens
        ok = (bool(np.all(ops == OP_MESSAGE)) and bool(np.all(lens >= 22))
              and bool(np.all(ends[:-1] == offs[1:])) and int(ends[-1]) == self.start + size
              and bool(np.all(_gather_as(buf, offs + 9, '<u2') == cids)))
        return offs if ok else None


def _read_chunk(scan: _FileScan, buf: Any, pos: int, end: int) -> tuple[_PendingChunk | None, str | None]:
    """Decode the complete chunk record at buf[pos:end] (CRC checked)."""
    body = pos + 9
    try:
        _t0, _t1, usize, crc = struct.unpack_from('<QQQI', buf, body)
        (clen,) = _U32.unpack_from(buf, body + 28)
        compression = bytes(buf[body + 32:body + 32 + clen]).decode('ascii')
        rpos = body + 32 + clen
        (rlen,) = _U64.unpack_from(buf, rpos)
        rpos += 8
    except (struct.error, UnicodeDecodeError):
        return None, f'bad chunk record at byte {pos}'
    if rpos + rlen > end:
        return None, f'bad chunk record at byte {pos}'
    if compression == '':
        if usize != rlen:
            return None, f'bad chunk record at byte {pos}'
        raw, start, stop = buf, rpos, rpos + rlen
    else:
        try:
            raw = _decompress(compression, memoryview(buf)[rpos:rpos + rlen], usize)
        except Exception as exc:  # noqa: BLE001 - any decoder failure means damage
            return None, f'chunk at byte {pos} does not decompress ({exc})'
        if len(raw) != usize:
            return None, f'chunk at byte {pos} decompresses to the wrong size'
        start, stop = 0, len(raw)
    if crc and zlib.crc32(memoryview(raw)[start:stop]) != crc:
        return None, f'chunk at byte {pos} fails its CRC'
    return _PendingChunk(raw, start, stop, pos), None


def _read_cut_chunk(scan: _FileScan, buf: Any, pos: int) -> None:
    """Recover the complete records at the start of a chunk the file ends inside."""
    body = pos + 9
    try:
        (clen,) = _U32.unpack_from(buf, body + 28)
        compression = bytes(buf[body + 32:body + 32 + clen]).decode('ascii')
        rpos = body + 32 + clen + 8
    except (struct.error, UnicodeDecodeError):
        return
    avail = bytes(memoryview(buf)[rpos:])
    raw = avail if compression == '' else _decompress_partial(compression, avail)
    starts: list[int] = []
    _walk(scan, raw, 0, len(raw), starts)
    if starts:
        scan.segments.append(_Segment(np.frombuffer(raw, dtype=np.uint8),
                                      np.asarray(starts, dtype=np.int64)))


def _scan_mcap(path: Path, data: bytes) -> _FileScan:
    """Every schema, channel and message record of one MCAP file, in file order.

    The data section is walked record by record (the summary is never needed); reading stops
    at the first record that is cut or damaged, with the reason in ``scan.damage``.
    """
    scan = _FileScan(path)
    if not data:
        raise BagError(path, 'is empty (0 bytes)')
    if not data.startswith(MAGIC):
        if MAGIC.startswith(data):
            raise BagError(path, f'is cut inside the MCAP magic ({len(data)} bytes); nothing to read')
        raise BagError(path, 'is not an MCAP file (bad magic bytes)')
    end = len(data)
    pos = len(MAGIC)
    loose: list[int] = []            # message records outside chunks
    pending: _PendingChunk | None = None
    reason: str | None = None
    data_end = False
    unpack = _U64.unpack_from
    while True:
        if pos + 9 > end:
            reason = (f'ends at byte {pos} without a data-end record' if pos == end
                      else f'record header cut at byte {pos}')
            break
        op = data[pos]
        (ln,) = unpack(data, pos + 1)
        nxt = pos + 9 + ln
        if nxt > end:
            reason = f'{_CHUNK_CUT if op == OP_CHUNK else f"record (opcode 0x{op:02x}) cut"} at byte {pos}'
            break
        if op == 0:
            reason = f'invalid record (opcode 0) at byte {pos}'
            break
        if op == OP_MESSAGE_INDEX and pending is not None:
            try:
                (cid,) = _U16.unpack_from(data, pos + 9)
                (nbytes,) = _U32.unpack_from(data, pos + 11)
                if 6 + nbytes > ln or nbytes % 16:
                    raise struct.error
                pairs = np.frombuffer(data, dtype='<u8', count=nbytes // 8, offset=pos + 15)
                pending.indexes.append((cid, pairs[1::2]))
            except (struct.error, ValueError):
                pending.indexes.clear()
                pending.indexes.append((-1, np.zeros(0, dtype=np.int64)))  # unusable: walk
            pos = nxt
            continue
        if pending is not None:
            reason = pending.finish(scan)
            pending = None
            if reason:
                break
        if op == OP_MESSAGE:
            if ln < 22:
                reason = f'bad message record at byte {pos}'
                break
            loose.append(pos)
        elif op == OP_CHUNK:
            pending, reason = _read_chunk(scan, data, pos, nxt)
            if reason:
                break
        elif op in (OP_SCHEMA, OP_CHANNEL):
            reason = _parse_definition(scan, data, op, pos, nxt)
            if reason:
                break
        elif op == OP_DATA_END:
            data_end = True
            pos = nxt
            break
        elif op == OP_FOOTER:
            break
        pos = nxt
    if pending is not None:
        reason = pending.finish(scan) or reason
    if reason is not None:
        scan.damage = reason
        if reason.startswith(_CHUNK_CUT):
            _read_cut_chunk(scan, data, pos)
    elif not data.endswith(MAGIC) or end < pos + 9 + 20 + len(MAGIC):
        scan.summary_missing = True
    if loose:
        scan.segments.insert(0, _Segment(np.frombuffer(data, dtype=np.uint8),
                                         np.asarray(loose, dtype=np.int64)))
    return scan


# --------------------------------------------------------------------------------------
# Reading: the bag
# --------------------------------------------------------------------------------------
def _stride(offsets: np.ndarray) -> int | None:
    """The constant step between offsets, if there is one (records of one topic usually have it)."""
    if len(offsets) < 2:
        return 0 if len(offsets) else None
    d = np.diff(offsets)
    return int(d[0]) if d[0] > 0 and bool(np.all(d == d[0])) else None


def _gather(buf: np.ndarray, offsets: np.ndarray, nbytes: int, stride: int | None = None) -> np.ndarray:
    """(n, nbytes) uint8: buf[offsets[i]:offsets[i] + nbytes] for every i (clipped at the end)."""
    n = len(offsets)
    if stride is not None and n and int(offsets[-1]) + nbytes <= len(buf) and offsets[0] >= 0:
        return np.lib.stride_tricks.as_strided(buf[int(offsets[0]):], shape=(n, nbytes),
                                               strides=(stride, 1), writeable=False).copy()
    idx = offsets[:, None] + np.arange(nbytes, dtype=np.int64)
    np.clip(idx, 0, len(buf) - 1, out=idx)
    return buf[idx]


def _gather_as(buf: np.ndarray, offsets: np.ndarray, dtype: str, stride: int | None = None) -> np.ndarray:
    """buf read as ``dtype`` at every offset (unaligned reads are fine)."""
    dt = np.dtype(dtype)
    n = len(offsets)
    if stride is not None and n and int(offsets[-1]) + dt.itemsize <= len(buf) and offsets[0] >= 0:
        view = np.ndarray((n,), dtype=dt, buffer=buf, offset=int(offsets[0]), strides=(stride,))
        return view.copy()
    return np.ascontiguousarray(_gather(buf, offsets, dt.itemsize)).view(dt).reshape(-1)


class TopicInfo(NamedTuple):
    """A topic in a bag: full name, message type, number of messages."""

    name: str
    msgtype: str
    count: int


class _Part(NamedTuple):
    buf: np.ndarray
    data_offsets: np.ndarray     # start of each message's CDR bytes in buf
    lengths: np.ndarray
    log_times: np.ndarray
    stride: int | None           # constant step of data_offsets, when there is one


class _Topic:
    def __init__(self, name: str, msgtype: str, encoding: str) -> None:
        self.name = name
        self.msgtype = msgtype
        self.encoding = encoding
        self.parts: list[_Part] = []
        self._order: np.ndarray | None = None
        self._sorted = False

    @property
    def count(self) -> int:
        return sum(len(p.lengths) for p in self.parts)

    def order(self) -> np.ndarray | None:
        """Permutation to log-time order (stable), or None when already in order."""
        if not self._sorted:
            logs = self.log_times_file_order()
            if len(logs) > 1 and np.any(logs[1:] < logs[:-1]):
                self._order = np.argsort(logs, kind='stable')
            self._sorted = True
        return self._order

    def log_times_file_order(self) -> np.ndarray:
        if not self.parts:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([p.log_times for p in self.parts])

    def raw(self, i: int) -> bytes:
        """Message i in file order."""
        for p in self.parts:
            if i < len(p.lengths):
                o = int(p.data_offsets[i])
                return p.buf[o:o + int(p.lengths[i])].tobytes()
            i -= len(p.lengths)
        raise IndexError(i)

    def gather(self, offset: int, dtype: str) -> np.ndarray:
        return np.concatenate([_gather_as(p.buf, p.data_offsets + offset, dtype, p.stride)
                               for p in self.parts])

    def gather_bytes(self, offset: int, nbytes: int) -> np.ndarray:
        return np.concatenate([_gather(p.buf, p.data_offsets + offset, nbytes, p.stride)
                               for p in self.parts])

    def lengths(self) -> np.ndarray:
        return np.concatenate([p.lengths for p in self.parts])


class Bag:
    """A bag read into memory: its topics, decoded column-wise or message by message.

    ``warnings`` lists what was repaired (truncation, missing metadata.yaml, ...);
    ``truncated`` is True when data was lost at the end of a file.
    """

    def __init__(self, path: Path, files: list[Path], scans: list[_FileScan], warnings: list[str]) -> None:
        self.path = path
        self.files = files
        self.warnings = warnings
        self.truncated = any(s.damage for s in scans)
        self._topics: dict[str, _Topic] = {}
        self._build(scans)
        self._store = _bag_typestore(self.path, scans, self._topics)
        self._leaves_cache: dict[str, Any] = {}

    @property
    def name(self) -> str:
        return _run_name(self.path)

    def _build(self, scans: list[_FileScan]) -> None:
        for scan in scans:
            for seg in scan.segments:
                starts = seg.starts
                step = _stride(starts)
                cids = _gather_as(seg.buf, starts + 9, '<u2', step)
                lens = _gather_as(seg.buf, starts + 1, '<u8', step).astype(np.int64) - 22
                logs = _gather_as(seg.buf, starts + 15, '<u8', step).astype(np.int64)
                for cid in np.unique(cids):
                    channel = scan.channels.get(int(cid))
                    if channel is None:
                        raise BagError(scan.path, f'message on channel {int(cid)} that was never defined')
                    schema = scan.schemas.get(channel.schema_id)
                    msgtype = schema.name if schema else ''
                    topic = self._topics.get(channel.topic)
                    if topic is None:
                        topic = self._topics[channel.topic] = _Topic(channel.topic, msgtype, channel.encoding)
                    elif topic.msgtype != msgtype:
                        raise BagError(scan.path, f'has two types, {topic.msgtype} and {msgtype}',
                                       topic=channel.topic)
                    sel = cids == cid
                    offs = starts[sel] + _MSG_HEADER
                    topic.parts.append(_Part(seg.buf, offs, lens[sel], logs[sel], _stride(offs)))
            for channel in scan.channels.values():   # topics that have no messages (yet)
                if channel.topic not in self._topics:
                    schema = scan.schemas.get(channel.schema_id)
                    self._topics[channel.topic] = _Topic(channel.topic, schema.name if schema else '',
                                                         channel.encoding)

    # -- topics -------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, TopicInfo]:
        return {name: TopicInfo(name, t.msgtype, t.count) for name, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def find_topic(self, name: str, *, choice: Mapping[str, str] | None = None,
                   required: bool = True) -> str | None:
        """The full name of the topic called ``name`` by its last segment.

        ``wheel_center`` matches ``/wheel_center`` and ``/rig/wheel_center``; a name with a
        slash inside (``rig/wheel_center``) must match the whole topic. Where several topics
        match, ``choice[name]`` (a full topic name) picks one; otherwise it is an error.
        """
        base = name.strip('/').split('/')[-1]
        if choice and (base in choice or name in choice):
            picked = choice.get(name, choice.get(base))
            full = '/' + picked.strip('/')
            found = [t for t in self._topics if '/' + t.strip('/') == full]
            if not found:
                raise BagError(self.path, f'chosen for {base} but not in the bag (topics: '
                                          f'{self._topic_list()})', topic=picked)
            return found[0]
        if '/' in name.strip('/'):
            full = '/' + name.strip('/')
            found = [t for t in self._topics if '/' + t.strip('/') == full]
        else:
            found = [t for t in self._topics if t.strip('/').split('/')[-1] == base]
        if len(found) > 1:
            raise BagError(self.path, f'{len(found)} topics match: {", ".join(sorted(found))}; '
                                      f'pick one (topic_choice={{{base!r}: TOPIC}})',
                           topic=base)
        if not found:
            if required:
                raise BagError(self.path, f'not in the bag (topics: {self._topic_list()})', topic=base)
            return None
        return found[0]

    def _topic_list(self) -> str:
        return ', '.join(f'{t} [{v.msgtype}]' for t, v in sorted(self._topics.items())) or 'none'

    def _topic(self, topic: str) -> _Topic:
        t = self._topics.get(topic)
        if t is None:
            raise BagError(self.path, f'not in the bag (topics: {self._topic_list()})', topic=topic)
        if t.encoding != 'cdr':
            raise BagError(self.path, f'message encoding {t.encoding!r} is not cdr', topic=topic)
        if t.msgtype not in self._store.fielddefs:
            raise BagError(self.path, f'no definition of its type {t.msgtype!r} in the bag', topic=topic)
        return t

    def log_times(self, topic: str) -> np.ndarray:
        """Log times [ns] of the topic's messages, in log-time order."""
        t = self._topic(topic)
        logs = t.log_times_file_order()
        order = t.order()
        return logs if order is None else logs[order]

    # -- decoding -----------------------------------------------------------------------
    def messages(self, topic: str) -> list[Any]:
        """All messages of the topic as rosbags objects (the bag's own types), in log-time order."""
        t = self._topic(topic)
        n = t.count
        order = t.order()
        idx = range(n) if order is None else order.tolist()
        return [self._deserialize(t, int(i)) for i in idx]

    def _deserialize(self, t: _Topic, i: int) -> Any:
        try:
            return self._store.deserialize_cdr(t.raw(i), t.msgtype)
        except Exception as exc:  # rosbags raises assorted errors on malformed CDR
            raise BagError(self.path, f'message {i} does not decode as {t.msgtype} ({exc})',
                           topic=t.name) from None

    def columns(self, topic: str, paths: Sequence[str]) -> dict[str, np.ndarray]:
        """Fields of every message of the topic as arrays, in log-time order.

        ``paths`` are dotted field paths (``'pose.position.x'``, ``'header.frame_id'``,
        ``'data[2]'``); ``'header.stamp'`` gives the stamp as int64 nanoseconds. Strings come
        back as object arrays. Fixed-layout messages are decoded with numpy straight from the
        CDR bytes; other types, and messages whose strings differ in length from the first
        message's, go through rosbags' deserializer.
        """
        t = self._topic(topic)
        wanted = list(paths)
        n = t.count
        out: dict[str, np.ndarray] = {}
        ok = np.zeros(n, dtype=bool)
        leaves = self._leaves(t.msgtype)
        layout = _layout_of_message(leaves, t.raw(0)) if leaves is not None and n else None
        if layout is not None:
            known = {'header.stamp'} if 'header.stamp.sec' in layout.fields else set()
            known |= set(layout.fields) | set(layout.strings) | set(layout.sequences)
            missing = [p for p in wanted if p not in known]
            if missing:
                raise BagError(self.path, f'{t.msgtype} has no field {missing[0]!r}', topic=t.name)
            ok = t.lengths() >= layout.size
            head = t.gather_bytes(0, 2)
            ok &= (head[:, 0] == 0) & (head[:, 1] == 1)
            for off, length in layout.strings.values():
                ok &= t.gather(off, '<u4') == length
            for _dt, off, _data, count in layout.sequences.values():
                ok &= t.gather(off, '<u4') == count
            for p in wanted:
                if p == 'header.stamp':
                    s_dt, s_off = layout.fields['header.stamp.sec']
                    ns_dt, ns_off = layout.fields['header.stamp.nanosec']
                    out[p] = (t.gather(s_off, s_dt).astype(np.int64) * 1_000_000_000
                              + t.gather(ns_off, ns_dt).astype(np.int64))
                elif p in layout.fields:
                    dt, off = layout.fields[p]
                    out[p] = t.gather(off, dt)
                elif p in layout.sequences:
                    dt, _off, data_off, count = layout.sequences[p]
                    size = np.dtype(dt).itemsize
                    rows = np.ascontiguousarray(t.gather_bytes(data_off, count * size))
                    out[p] = rows.view(dt).reshape(n, count).astype(np.dtype(dt).newbyteorder('='))
                else:
                    off, length = layout.strings[p]
                    out[p] = _decode_strings(t.gather_bytes(off + 4, length - 1))
        slow = np.flatnonzero(~ok).tolist()
        if slow:
            values: dict[str, list[Any]] = {p: [] for p in wanted}
            for i in slow:
                msg = self._deserialize(t, i)
                for p in wanted:
                    try:
                        values[p].append(_get_path(msg, p))
                    except (AttributeError, IndexError, TypeError):
                        raise BagError(self.path, f'{t.msgtype} has no field {p!r}',
                                       topic=t.name) from None
            for p in wanted:
                col = _to_array(values[p])
                if p not in out:
                    out[p] = col if len(slow) == n else np.empty(n, dtype=col.dtype)
                if len(slow) != n:
                    if out[p].ndim == 2:        # a sequence decoded fast: one array per message
                        rows = np.empty(n, dtype=object)
                        rows[:] = list(out[p])
                        out[p] = rows
                    if out[p].dtype != col.dtype and col.dtype == object:
                        out[p] = out[p].astype(object)
                    out[p][slow] = col
        if n == 0:
            out = {p: np.zeros(0, dtype=np.int64 if p == 'header.stamp' else np.float64) for p in wanted}
        order = t.order()
        if order is not None:
            out = {p: v[order] for p, v in out.items()}
        return out

    def _leaves(self, msgtype: str) -> Any:
        if msgtype not in self._leaves_cache:
            self._leaves_cache[msgtype] = _leaves(self._store, msgtype)
        return self._leaves_cache[msgtype]


def _get_path(msg: Any, path: str) -> Any:
    if path == 'header.stamp':
        return _stamp_of(msg)
    value = msg
    for m in _PATH_RE.finditer(path):
        value = getattr(value, m.group(1))
        if m.group(2) is not None:
            value = value[int(m.group(2))]
    return value


def _to_array(values: list[Any]) -> np.ndarray:
    """Numbers -> a numeric array; anything else (strings, arrays) -> an object array."""
    if values and all(isinstance(v, (bool, int, float, np.number)) for v in values):
        return np.asarray(values)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _decode_strings(rows: np.ndarray) -> np.ndarray:
    n = rows.shape[0]
    out = np.empty(n, dtype=object)
    if n == 0:
        return out
    if rows.shape[1] == 0 or bool((rows == rows[0]).all()):
        out[:] = rows[0].tobytes().decode('utf-8', 'replace')
        return out
    keys = np.ascontiguousarray(rows).view(f'V{rows.shape[1]}').reshape(n)
    uniq, inverse = np.unique(keys, return_inverse=True)
    decoded = [u.tobytes().decode('utf-8', 'replace') for u in uniq]
    for k, s in enumerate(decoded):
        out[inverse.reshape(n) == k] = s
    return out


def _bag_typestore(path: Path, scans: list[_FileScan], topics: dict[str, _Topic]) -> Any:
    """A typestore with the types defined by the bag's own schemas (standard ones as fallback)."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    types: dict[str, Any] = {}
    seen: set[tuple[str, str, str]] = set()
    for scan in scans:
        for schema in scan.schemas.values():
            key = (schema.name, schema.encoding, schema.data)
            if key in seen or not schema.data:
                continue
            seen.add(key)
            try:
                if schema.encoding == 'ros2msg':
                    types.update(get_types_from_msg(schema.data, schema.name))
                elif schema.encoding in ('ros2idl', 'omgidl'):
                    sep = '=' * 80 + '\n'
                    if schema.data.startswith(f'{sep}IDL: '):
                        for part in schema.data.split(sep)[1:]:
                            types.update(get_types_from_idl(part.split('\n', 1)[1]))
                    else:
                        types.update(get_types_from_idl(schema.data))
            except Exception as exc:  # rosbags' parsers raise several kinds
                users = [t.name for t in topics.values() if t.msgtype == schema.name]
                raise BagError(scan.path, f'cannot parse the schema of {schema.name} ({exc})',
                               topic=users[0] if users else None) from None
    store = get_typestore(Stores.EMPTY)
    fallback = typestore().fielddefs
    for t in topics.values():  # schemaless channels: use the standard definition if known
        if t.msgtype and t.msgtype not in types and t.msgtype in fallback:
            _add_with_deps(types, fallback, t.msgtype)
    try:
        store.register(types)
    except Exception as exc:  # conflicting definitions across schemas
        raise BagError(path, f'conflicting message definitions in the bag ({exc})') from None
    return store


def _add_with_deps(types: dict[str, Any], fielddefs: Mapping[str, Any], msgtype: str) -> None:
    nodetype = _nodetype()
    if msgtype in types:
        return
    types[msgtype] = fielddefs[msgtype]
    for _name, (kind, spec) in fielddefs[msgtype][1]:
        if kind == nodetype.NAME:
            _add_with_deps(types, fielddefs, spec)
        elif kind in (nodetype.ARRAY, nodetype.SEQUENCE) and spec[0][0] == nodetype.NAME:
            _add_with_deps(types, fielddefs, spec[0][1])


def _run_name(path: Path) -> str:
    """Bag file name without its extension, or the bag folder's name."""
    return path.name if path.is_dir() else path.stem


def _bag_files(path: Path, notes: list[str]) -> tuple[Path, list[Path]]:
    """(bag path, its .mcap files in order) for a rosbag2 directory, a metadata.yaml or an .mcap."""
    if path.name == 'metadata.yaml' and path.is_file():
        path = path.parent
    if not path.exists():
        raise BagError(path, 'no such file or directory')
    if path.is_file():
        if path.suffix in ('.db3', '.sqlite3'):
            raise BagError(path, 'is sqlite3 storage; only MCAP bags are supported '
                                 '(convert with `ros2 bag convert` or rosbags-convert)')
        return path, [path]
    meta_path = path / 'metadata.yaml'
    if meta_path.is_file():
        try:
            meta = yaml.safe_load(meta_path.read_text(encoding='utf-8'))
            info = meta['rosbag2_bagfile_information']
            storage = info.get('storage_identifier', 'mcap')
            rel = list(info.get('relative_file_paths') or [])
            mode = (info.get('compression_mode') or '').upper()
        except Exception as exc:  # noqa: BLE001 - any malformed yaml is the same error
            raise BagError(meta_path, f'is not rosbag2 metadata ({exc})') from None
        if storage != 'mcap':
            raise BagError(path, f'is {storage} storage; only MCAP bags are supported '
                                 '(convert with `ros2 bag convert` or rosbags-convert)')
        if mode == 'MESSAGE':
            raise BagError(path, 'uses per-message compression, which is not supported; '
                                 'use file or chunk (storage) compression')
        files = [path / r for r in rel]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise BagError(missing[0], 'listed in metadata.yaml but missing')
        if files:
            return path, files
    found = sorted(path.glob('*.mcap'), key=_natural_key) + sorted(path.glob('*.mcap.zstd'), key=_natural_key)
    if not found:
        if any(path.glob('*.db3')):
            raise BagError(path, 'is sqlite3 storage; only MCAP bags are supported')
        raise BagError(path, 'is not a bag: no metadata.yaml and no .mcap file')
    if not meta_path.is_file():
        notes.append(f'{path}: no metadata.yaml (the recording did not finish?); '
                     f'reading {", ".join(f.name for f in found)}')
    return path, found


def _natural_key(p: Path) -> list[Any]:
    return [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', p.name)]


def _emit(notes: list[str]) -> None:
    for note in notes:
        _warnings.warn(note, BagWarning, stacklevel=3)


def open_bag(path: str | Path, *, strict: bool = False) -> Bag:
    """Read a bag (rosbag2 directory or bare .mcap) into memory.

    A file cut short (or damaged at the end) is read up to its last intact record, with a
    :class:`BagWarning` and a note in ``Bag.warnings``; ``strict=True`` makes it an error.
    """
    bag = _open_bag(Path(path), strict=strict)
    _emit(bag.warnings)
    return bag


def _open_bag(path: Path, *, strict: bool) -> Bag:
    notes: list[str] = []
    path, files = _bag_files(path, notes)
    scans = []
    for f in files:
        try:
            data = f.read_bytes()
        except OSError as exc:
            raise BagError(f, f'cannot read ({exc.strerror})') from None
        if f.name.endswith('.zstd'):
            from backports import zstd
            try:
                data = zstd.decompress(data)
            except Exception as exc:  # noqa: BLE001
                raise BagError(f, f'does not decompress as zstd ({exc})') from None
        scan = _scan_mcap(f, data)
        if scan.damage:
            n = sum(len(s.starts) for s in scan.segments)
            note = (f'{f}: truncated or damaged ({scan.damage}); read the {n} complete messages '
                    'up to there, the rest is lost')
            if strict:
                raise BagError(f, f'truncated or damaged ({scan.damage}); strict mode')
            notes.append(note)
        elif scan.summary_missing:
            if strict:
                raise BagError(f, 'has no MCAP summary/footer (cut after its data); strict mode')
            notes.append(f'{f}: no MCAP summary/footer (cut after its data section); all data read')
        scans.append(scan)
    if strict and notes:
        raise BagError(path, notes[0].split(': ', 1)[-1] + '; strict mode')
    return Bag(path, files, scans, notes)


# --------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------
class ProfileSample(NamedTuple):
    """One RoadProfile message: header stamp [ns], x [m], z [m], frame_id."""

    stamp_ns: int
    x: np.ndarray
    z: np.ndarray
    frame_id: str = DEFAULT_FRAME_ID

    @property
    def t(self) -> float:
        return self.stamp_ns * 1e-9


@dataclass(eq=False)
class Run:
    """One measurement run: wheel-centre path, measured force and the road profile.

    ``profile`` is (x, z) of the RoadProfile in effect at the first pose (the last one
    stamped at or before it); ``profiles`` keeps every RoadProfile with its stamp.
    ``stamp_ns`` are the exact header stamps (``t`` is the same in float seconds);
    ``frame_ids`` is set only when the poses' frame ids differ (else all are ``frame_id``).
    ``y`` is the pose's lateral position (zeros when not given); ``orientation`` the poses'
    quaternions as an (n, 4) array x, y, z, w, or None when every pose has the identity.
    """

    name: str
    x: np.ndarray
    z: np.ndarray
    t: np.ndarray
    fz: np.ndarray | None
    profile: tuple[np.ndarray, np.ndarray]
    frame_id: str = DEFAULT_FRAME_ID
    source: Path | None = None
    warnings: list[str] = field(default_factory=list)
    stamp_ns: np.ndarray | None = None
    profiles: list[ProfileSample] = field(default_factory=list)
    frame_ids: np.ndarray | None = None
    topics: dict[str, str] = field(default_factory=dict)
    truncated: bool = False
    y: np.ndarray | None = None
    orientation: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=np.float64)
        self.z = np.asarray(self.z, dtype=np.float64)
        self.y = (np.zeros(len(self.x)) if self.y is None else np.asarray(self.y, dtype=np.float64))
        if self.orientation is not None:
            self.orientation = np.asarray(self.orientation, dtype=np.float64).reshape(-1, 4)
        self.t = np.asarray(self.t, dtype=np.float64)
        if self.fz is not None:
            self.fz = np.asarray(self.fz, dtype=np.float64)
        self.profile = (np.asarray(self.profile[0], dtype=np.float64),
                        np.asarray(self.profile[1], dtype=np.float64))
        self.stamp_ns = (seconds_to_ns(self.t) if self.stamp_ns is None
                         else np.asarray(self.stamp_ns, dtype=np.int64))
        n = len(self.x)
        for label, arr in (('z', self.z), ('t', self.t), ('stamp_ns', self.stamp_ns),
                           ('fz', self.fz), ('y', self.y), ('orientation', self.orientation)):
            if arr is not None and len(arr) != n:
                raise BagError(self.source, f'run {self.name}: {label} has {len(arr)} samples, x has {n}')
        if not self.profiles:
            first = int(self.stamp_ns[0]) if n else 0
            self.profiles = [ProfileSample(first, self.profile[0], self.profile[1], self.frame_id)]

    @classmethod
    def from_arrays(cls, name: str, x: Any, z: Any, t: Any, fz: Any = None, *,
                    profile: tuple[Any, Any], frame_id: str = DEFAULT_FRAME_ID) -> Run:
        return cls(name=name, x=x, z=z, t=t, fz=fz, profile=profile, frame_id=frame_id)

    def __len__(self) -> int:
        return len(self.x)

    @property
    def load_n(self) -> float:
        """Mean measured force over the first 5 % of the samples (the flat road before the obstacle)."""
        if self.fz is None:
            raise BagError(self.source, f'run {self.name} has no measured force; no load',
                           topic=self.topics.get('measured_force', 'measured_force'))
        k = max(1, int(math.ceil(LOAD_FRACTION * len(self.fz))))
        return float(np.nanmean(self.fz[:k]))

    @property
    def speed_mps(self) -> float:
        """Median dx/dt over consecutive samples [m/s]; nan with fewer than two samples."""
        if len(self.x) < 2:
            return math.nan
        v = np.diff(self.x) / np.diff(self.t)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else math.nan


def _check_series(path: Path, topic: str, stamps: np.ndarray, values: Mapping[str, np.ndarray],
                  allow_nonfinite: bool, notes: list[str]) -> None:
    if len(stamps) > 1:
        bad = np.flatnonzero(stamps[1:] <= stamps[:-1])
        if bad.size:
            i = int(bad[0]) + 1
            raise BagError(path, f'message {i} (stamp {stamps[i] * 1e-9:.9f} s) is not after message '
                                 f'{i - 1} ({stamps[i - 1] * 1e-9:.9f} s); samples must be in increasing '
                                 f'time ({bad.size} such)', topic=topic)
    for label, v in values.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            i = int(bad[0])
            text = f'non-finite {label} at message {i} ({label}={float(v[i])!r}; {bad.size} such)'
            if not allow_nonfinite:
                raise BagError(path, text, topic=topic)
            notes.append(f'{path}: topic {topic}: {text}')


def _pair(path: Path, pose_topic: str, force_topic: str, tp: np.ndarray, tf: np.ndarray,
          policy: str, notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Indices (pose, force) of the pairs, by header stamp to PAIRING_TOLERANCE_NS."""
    if len(tf) == 0:
        j = np.zeros(len(tp), dtype=np.int64)
        hit = np.zeros(len(tp), dtype=bool)
    else:
        j = np.searchsorted(tf, tp)
        left = np.clip(j - 1, 0, len(tf) - 1)
        right = np.clip(j, 0, len(tf) - 1)
        use_left = np.abs(tp - tf[left]) <= np.abs(tf[right] - tp)
        j = np.where(use_left, left, right)
        hit = np.abs(tf[j] - tp) <= PAIRING_TOLERANCE_NS
    ip = np.flatnonzero(hit)
    jf = j[hit]
    if jf.size > 1 and np.any(jf[1:] == jf[:-1]):
        raise BagError(path, f'poses closer than {PAIRING_TOLERANCE_NS} ns share a force sample; '
                             'cannot pair by stamp', topic=pose_topic)
    lone_poses = len(tp) - ip.size
    lone_forces = len(tf) - jf.size
    if lone_poses or lone_forces:
        first = (tp[~hit][0] * 1e-9) if lone_poses else (np.delete(tf, jf)[0] * 1e-9)
        text = (f'{lone_poses} of {len(tp)} poses have no {force_topic} within 1 us and '
                f'{lone_forces} of {len(tf)} forces no {pose_topic} (first at {first:.6f} s)')
        if ip.size < MIN_PAIRED_FRACTION * len(tp):
            raise BagError(path, f'{text}: pose and force stamps do not match (different clocks?)',
                           topic=force_topic)
        if policy == 'error':
            raise BagError(path, f'{text} (unpaired samples are an error in strict mode)',
                           topic=force_topic)
        action = 'dropped' if policy == 'drop' else 'poses kept with fz=nan, forces dropped'
        notes.append(f'{path}: topic {force_topic}: {text}; {action}')
    return ip, jf


def read_run(path: str | Path, *, strict: bool = False, topic_choice: Mapping[str, str] | None = None,
             require_force: bool = True, unpaired: str | None = None,
             allow_nonfinite: bool = False) -> Run:
    """Read a measurement bag into a :class:`Run`.

    Topics ``wheel_center``, ``road_profile`` and ``measured_force`` are found by their last
    name segment (``topic_choice={'wheel_center': '/rig/wheel_center'}`` picks one where
    several match). ``require_force=False`` accepts a bag without ``measured_force``
    (``Run.fz`` is then None). Unpaired samples: ``unpaired`` = ``'drop'`` (default),
    ``'nan'`` or ``'error'`` (the default under ``strict``); see the module docstring.
    ``allow_nonfinite=True`` keeps non-finite samples (with a warning) instead of failing,
    for a replay that must count them as rejected the way the node does.
    """
    if unpaired is None:
        unpaired = 'error' if strict else 'drop'
    if unpaired not in ('drop', 'nan', 'error'):
        raise BagError(path, f"unpaired must be 'drop', 'nan' or 'error', not {unpaired!r}")
    bag = _open_bag(Path(path), strict=strict)
    notes = list(bag.warnings)
    src = bag.path
    if bag.message_count == 0:
        raise BagError(src, 'has no messages' + (' (truncated)' if bag.truncated else ''))
    pose_topic = bag.find_topic('wheel_center', choice=topic_choice)
    profile_topic = bag.find_topic('road_profile', choice=topic_choice)
    force_topic = bag.find_topic('measured_force', choice=topic_choice, required=require_force)
    _expect_type(bag, pose_topic, POSE_STAMPED)
    _expect_type(bag, profile_topic, ROAD_PROFILE_TYPE)
    if force_topic is not None:
        _expect_type(bag, force_topic, WRENCH_STAMPED)

    quat = ['pose.orientation.x', 'pose.orientation.y', 'pose.orientation.z', 'pose.orientation.w']
    cols = bag.columns(pose_topic, ['header.stamp', 'header.frame_id', 'pose.position.x',
                                    'pose.position.y', 'pose.position.z', *quat])
    stamps = cols['header.stamp']
    if len(stamps) == 0:
        raise BagError(src, 'has no messages' + (' (truncated)' if bag.truncated else ''),
                       topic=pose_topic)
    x = np.asarray(cols['pose.position.x'], dtype=np.float64)
    z = np.asarray(cols['pose.position.z'], dtype=np.float64)
    y = np.asarray(cols['pose.position.y'], dtype=np.float64)
    q = np.stack([np.asarray(cols[k], dtype=np.float64) for k in quat], axis=1)
    identity = bool(np.all(q[:, :3] == 0.0) and np.all(q[:, 3] == 1.0))
    orientation = None if identity else q
    _check_series(src, pose_topic, stamps, {'x': x, 'z': z}, allow_nonfinite, notes)
    frame_ids = cols['header.frame_id']

    fz = None
    if force_topic is not None:
        fcols = bag.columns(force_topic, ['header.stamp', 'wrench.force.z'])
        fstamps = fcols['header.stamp']
        force = np.asarray(fcols['wrench.force.z'], dtype=np.float64)
        if len(fstamps) == 0:
            if require_force:
                raise BagError(src, 'has no messages', topic=force_topic)
            notes.append(f'{src}: topic {force_topic}: no messages; run has no force')
        else:
            _check_series(src, force_topic, fstamps, {'force.z': force}, allow_nonfinite, notes)
            ip, jf = _pair(src, pose_topic, force_topic, stamps, fstamps, unpaired, notes)
            if unpaired == 'nan':
                fz = np.full(len(stamps), np.nan)
                fz[ip] = force[jf]
            else:
                fz = force[jf]
                if len(ip) != len(stamps):
                    stamps, x, y, z, frame_ids = stamps[ip], x[ip], y[ip], z[ip], frame_ids[ip]
                    if orientation is not None:
                        orientation = orientation[ip]

    profiles = _read_profiles(bag, profile_topic)
    if not profiles:
        raise BagError(src, 'has no messages' + (' (truncated)' if bag.truncated else ''),
                       topic=profile_topic)
    before = [p for p in profiles if p.stamp_ns <= int(stamps[0])]
    if before:
        chosen = before[-1]
    else:
        text = (f'no profile stamped at or before the first pose ({stamps[0] * 1e-9:.6f} s); '
                f'the first is at {profiles[0].t:.6f} s')
        if strict:
            raise BagError(src, text + '; strict mode', topic=profile_topic)
        notes.append(f'{src}: topic {profile_topic}: {text}; using it')
        chosen = profiles[0]

    frame_id = str(frame_ids[0])
    varying = bool(np.any(frame_ids != frame_id))
    if varying:
        notes.append(f'{src}: topic {pose_topic}: frame_id varies ({sorted(set(frame_ids.tolist()))})')
    run = Run(name=bag.name, x=x, z=z, t=stamps * 1e-9, fz=fz, profile=(chosen.x, chosen.z),
              frame_id=frame_id, source=src, warnings=notes, stamp_ns=stamps, profiles=profiles,
              frame_ids=frame_ids if varying else None,
              topics={'wheel_center': pose_topic, 'road_profile': profile_topic,
                      **({'measured_force': force_topic} if force_topic else {})},
              truncated=bag.truncated, y=y, orientation=orientation)
    _emit(notes)
    return run


def _expect_type(bag: Bag, topic: str, msgtype: str) -> None:
    have = bag.topics[topic].msgtype
    if have != msgtype:
        raise BagError(bag.path, f'has type {have or "(no schema)"}, expected {msgtype}', topic=topic)


def _read_profiles(bag: Bag, topic: str) -> list[ProfileSample]:
    from ..model.road import ProfileError, RoadProfile

    out = []
    for i, msg in enumerate(bag.messages(topic)):
        try:
            prof = RoadProfile(np.asarray(msg.x, dtype=np.float64), np.asarray(msg.z, dtype=np.float64))
        except ProfileError as exc:
            raise BagError(bag.path, f'message {i}: {exc}', topic=topic) from None
        out.append(ProfileSample(_stamp_of(msg), prof.x, prof.z, msg.header.frame_id))
    return out


# --------------------------------------------------------------------------------------
# Writing runs
# --------------------------------------------------------------------------------------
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
        main = {'name': d.pop('name', 'run'), 'x': d.pop('x'), 'z': d.pop('z'), 'fz': d.pop('fz', None),
                'frame_id': d.pop('frame_id', DEFAULT_FRAME_ID)}
    except KeyError as exc:
        raise BagError(None, f'write_run: missing {exc.args[0]!r}') from None
    extra = set(d) - {'profiles', 'frame_ids', 'source', 'warnings', 'topics', 'truncated', 'y',
                      'orientation'}
    if extra:
        raise BagError(None, f'write_run: unknown key {sorted(extra)[0]!r} (expected x, y, z, t or '
                             'stamp_ns, fz, profile, frame_id, orientation, name)')
    return Run(t=t, profile=profile, stamp_ns=stamp_ns, **main, **d)


def write_run(path: str | Path, run_or_arrays: Run | Mapping[str, Any], *, layout: str = 'auto',
              overwrite: bool = False, extra_topics: Mapping[str, Any] | None = None,
              backend: str = 'fast', compression: str = 'none') -> Path:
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
    stamps = _check_stamps(run.stamp_ns, 'pose stamps')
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
    if backend == 'fast':
        with BagWriter(path, layout, overwrite=overwrite, compression=compression) as w:
            for msg in profile_msgs:
                w.write_msg(ROAD_PROFILE, msg)
            default_log = int(stamps[0]) if len(stamps) else 0
            for topic, msgs in lists.items():
                for msg in msgs:
                    stamp = _stamp_of(msg)
                    w.write_msg(topic, msg, log_time=default_log if stamp is None else stamp)
            w.write_series(stamps, series, frame_id=frame)
        return path
    # Other tools: build each message as a rosbags object (slow, for tests and fixtures).
    messages: list[tuple[str, int, Any]] = [(ROAD_PROFILE, _stamp_of(m), m) for m in profile_msgs]
    for topic, msgs in lists.items():
        messages += [(topic, _stamp_of(m) or 0, m) for m in msgs]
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
    cols: dict[str, Any] = {'pose.position.x': run.x, 'pose.position.y': run.y,
                            'pose.position.z': run.z}
    if run.orientation is not None:
        for i, a in enumerate('xyzw'):
            cols[f'pose.orientation.{a}'] = run.orientation[:, i]
    return cols


def profile_message(sample: ProfileSample, store: Any = None) -> Any:
    """A RoadProfile rosbags message from a :class:`ProfileSample` (for ``BagWriter.write_msg``)."""
    return _profile_msg(typestore() if store is None else store, sample)


def _profile_msg(store: Any, p: ProfileSample) -> Any:
    sec, nsec = divmod(int(p.stamp_ns), 1_000_000_000)
    return _build_msg(store, ROAD_PROFILE_TYPE, {
        'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': p.frame_id},
        'x': np.asarray(p.x, dtype=np.float64), 'z': np.asarray(p.z, dtype=np.float64)})


def _msg_from_columns(store: Any, msgtype: str, columns: Mapping[str, Any], i: int, stamp: int,
                      frame_id: str) -> Any:
    nested: dict[str, Any] = {}
    sec, nsec = divmod(stamp, 1_000_000_000)
    nested['header'] = {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': str(frame_id)}
    for p, v in columns.items():
        node = nested
        parts = p.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = float(v[i] if np.ndim(v) else v)
    return _build_msg(store, msgtype, nested)


def _write_with_rosbags(path: Path, layout: str, overwrite: bool,
                        messages: list[tuple[str, int, Any]], store: Any) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    if _resolve_layout(path, layout) != 'rosbag2':
        raise BagError(path, "backend 'rosbags' writes the rosbag2 layout only")
    out = _AtomicOutput(path, True, overwrite)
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
        meta.write_text(meta.read_text(encoding='utf-8').replace(f'{out.tmp.name}.mcap',
                                                                 f'{path.name}.mcap'), encoding='utf-8')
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


def _write_with_mcap_ros2(path: Path, layout: str, overwrite: bool,
                          messages: list[tuple[str, int, Any]], store: Any, compression: str) -> None:
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    if _resolve_layout(path, layout) != 'mcap':
        raise BagError(path, "backend 'mcap_ros2' writes a bare .mcap only")
    ctype = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4,
             'zstd': CompressionType.ZSTD}.get(compression)
    if ctype is None:
        raise BagError(path, f'unknown compression {compression!r}')
    out = _AtomicOutput(path, False, overwrite)
    try:
        with open(out.tmp, 'xb') as fh:
            writer = Writer(fh, compression=ctype)
            schemas: dict[str, Any] = {}
            for topic, stamp, msg in messages:
                msgtype = msg.__msgtype__
                if msgtype not in schemas:
                    schemas[msgtype] = writer.register_msgdef(
                        msgtype, store.generate_msgdef(msgtype, ros_version=2)[0])
                writer.write_message(topic, schemas[msgtype], _to_plain(msg), log_time=stamp,
                                     publish_time=stamp)
            writer.finish()
        out.commit()
    except BaseException:
        out.abort()
        raise
