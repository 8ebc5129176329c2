"""Fixed-layout messages from numpy columns: n messages of one type serialized at once.

A :class:`Packer` holds the CDR template of one message type for given strings and sequence
counts (the frame_id, k row heights); :func:`pack_cdr` fills n rows of it from columns. The
byte offsets come from :func:`tire_enveloping.io.codec.layout` over the type's leaves
(:func:`tire_enveloping.io.msgtypes.leaves`); the bag writer packs whole MCAP record blocks the
same way (:meth:`tire_enveloping.io.writer.BagWriter.write_series`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from . import codec
from .errors import BagError
from .msgtypes import leaf_defaults, leaves, typestore
from .names import DEFAULT_FRAME_ID

__all__ = ["Packer", "pack_cdr", "sequence_counts", "series_length", "check_stamps", "fill_columns"]


def sequence_counts(leaf_list: list[tuple[str, str]], columns: Mapping[str, Any]) -> dict[str, int]:
    """Element count of every sequence leaf from its column (last axis), 0 when not given."""
    return {
        p: (int(np.shape(columns[p])[-1]) if p in columns and np.ndim(columns[p]) else 0)
        for p, t in leaf_list
        if t.endswith('[]')
    }


class Packer:
    """CDR bytes of one message type with given strings and sequence counts, as a template."""

    def __init__(
        self,
        store: Any,
        msgtype: str,
        strings: Mapping[str, str] | None = None,
        *,
        frame_id: str | None = None,
        counts: Mapping[str, int] | None = None,
    ) -> None:
        if msgtype not in store.fielddefs:
            raise BagError(None, f'unknown message type {msgtype}')
        found = leaves(store, msgtype)
        if found is None:
            raise BagError(
                None,
                f'{msgtype} is not a message of scalars, strings and numeric sequences; write it message by message',
            )
        strings = dict(strings or {})
        if frame_id is not None and any(p == 'header.frame_id' for p, _ in found):
            strings.setdefault('header.frame_id', frame_id)
        encoded = {path: strings.get(path, '').encode('utf-8') + b'\x00' for path, typ in found if typ == 'string'}
        unknown = set(strings) - set(encoded)
        if unknown:
            raise BagError(None, f'{msgtype} has no string field {sorted(unknown)[0]!r}')
        counts = dict(counts or {})
        lengths = [
            len(encoded[p]) if t == 'string' else counts.get(p, 0)
            for p, t in found
            if t == 'string' or t.endswith('[]')
        ]
        self.msgtype = msgtype
        self.leaves = found
        self.layout = codec.layout(found, lengths)
        self.template = codec.template(self.layout, encoded, leaf_defaults(store, msgtype))
        self.has_stamp = 'header.stamp.sec' in self.layout.fields


def pack_cdr(
    msgtype: str,
    columns: Mapping[str, Any],
    *,
    stamps_ns: Any = None,
    frame_id: str = DEFAULT_FRAME_ID,
    strings: Mapping[str, str] | None = None,
    store: Any = None,
) -> np.ndarray:
    """Serialize n messages at once: an (n, size) uint8 array of CDR messages.

    ``columns`` maps dotted field paths (``'wrench.force.z'``, ``'x'``) to arrays of length
    n or scalars, and a sequence (``'row_heights'``) to an ``(n, k)`` array or one ``(k,)``
    sequence for all (k fixed per call); fields not given get the .msg default (0, an empty
    sequence; a quaternion's w is 1). ``stamps_ns`` (int ns) fills ``header.stamp``,
    ``frame_id`` fills ``header.frame_id``. Row i equals rosbags' ``serialize_cdr`` of the
    same message byte for byte.
    """
    store = typestore() if store is None else store
    found = leaves(store, msgtype) if msgtype in store.fielddefs else []
    packer = Packer(store, msgtype, strings, frame_id=frame_id, counts=sequence_counts(found or [], columns))
    n = series_length(msgtype, columns, stamps_ns, packer.layout)
    out = np.empty((n, packer.layout.size), dtype=np.uint8)
    out[:] = np.frombuffer(packer.template, dtype=np.uint8)
    spec = codec.record_dtype(packer.layout)
    names, formats, offsets = (list(v) for v in zip(*spec)) if spec else ([], [], [])
    view = out.view(
        np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': packer.layout.size})
    ).reshape(n)
    fill_columns(view, '', packer, columns, stamps_ns)
    return out


def series_length(msgtype: str, columns: Mapping[str, Any], stamps_ns: Any, lay: codec.Layout | None = None) -> int:
    """The number of messages the columns (and stamps) describe; 1 when all are scalars."""
    n = None
    if stamps_ns is not None:
        n = np.shape(stamps_ns)[0]
    for path, value in columns.items():
        shape = np.shape(value)
        if lay is not None and path in lay.sequences and len(shape) < 2:
            continue  # one sequence for every message
        if shape:
            if n is not None and shape[0] != n:
                raise BagError(None, f'{msgtype}: column {path!r} has {shape[0]} values, expected {n}')
            n = shape[0]
    return 1 if n is None else n


def check_stamps(stamps: Any, what: str) -> np.ndarray:
    """Integer nanoseconds >= 0 as int64, or a BagError naming ``what``."""
    arr = np.asarray(stamps)
    if arr.dtype.kind not in 'iu':
        raise BagError(
            None, f'{what} must be integer nanoseconds, not {arr.dtype} (convert seconds with seconds_to_ns)'
        )
    arr = arr.astype(np.int64, copy=False)
    if arr.size and int(arr.min()) < 0:
        raise BagError(None, f'{what} must not be negative (got {int(arr.min())} ns)')
    return arr


def fill_columns(view: np.ndarray, prefix: str, packer: Packer, columns: Mapping[str, Any], stamps_ns: Any) -> None:
    """Write the columns (and the stamps) into a structured view of packed messages whose
    field names are ``prefix + path``."""
    lay = packer.layout
    fields = lay.fields
    for path, value in columns.items():
        if path in lay.sequences:
            if lay.sequences[path][3]:
                view[prefix + path] = value
            continue
        if path not in fields:
            if path in lay.strings:
                raise BagError(
                    None,
                    f'{packer.msgtype}: string field {path!r} is set per series '
                    '(frame_id= / strings=), not as a column',
                )
            valid = ', '.join([*fields, *lay.sequences])
            raise BagError(None, f'{packer.msgtype} has no numeric field {path!r} (fields: {valid})')
        view[prefix + path] = value
    if stamps_ns is not None:
        if not packer.has_stamp:
            raise BagError(None, f'{packer.msgtype} has no header.stamp to fill')
        stamps = check_stamps(stamps_ns, f'{packer.msgtype} stamps')
        sec, nsec = np.divmod(stamps, 1_000_000_000)
        if sec.size and int(sec.max()) > 2**31 - 1:
            raise BagError(None, f'{packer.msgtype}: stamp beyond 2038 does not fit header.stamp.sec')
        view[prefix + 'header.stamp.sec'] = sec
        view[prefix + 'header.stamp.nanosec'] = nsec
