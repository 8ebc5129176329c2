"""MCAP framing (writing; reading is :mod:`.mcap_scan`): the ``mcap`` package's record classes,
message payloads vectorised.

The file structure (Header, Schema, Channel, Chunk, MessageIndex, ChunkIndex, Statistics,
Metadata, MetadataIndex, DataEnd, SummaryOffset, Footer, https://mcap.dev/spec) is written and
parsed by ``mcap.records``; what is per message stays here, in numpy:

* a chunk's payload (its Message records) is built by the caller as whole blocks
  (:meth:`McapSink.add_records`) or buffered one record at a time (:meth:`McapSink.add_message`),
  and found again on reading from the chunk's message indexes with array operations;
* a MessageIndex's (log_time, offset) pairs are an (n, 2) uint64 array
  (:class:`ArrayMessageIndex`): ``mcap.records.MessageIndex`` packs and parses them one
  ``struct`` call per entry, 2.3 us per entry written and 6.5 us read here, which would cost
  a replay (3-4 messages per pose, ~1 M messages a second) more than everything else.

Reading (:func:`tire_enveloping.io.mcap_scan.scan_mcap`) walks the data section record by record and never needs the
summary, so a file cut short by a crash is read up to its last intact record: an
uncompressed chunk the file ends inside gives its complete leading messages, a compressed one
what its decoder can produce. ``mcap``'s own ``StreamReader`` raises on the cut without the
records of the cut chunk, and parses every MessageIndex entry in Python, so the record loop
is the project's (a few lines: opcode, length, bounds) and the records are the package's.

Writing (:class:`McapSink`): chunked (zstd through ``zstandard``, lz4 or none), one
MessageIndex per channel per chunk, the full summary (schemas, channels, statistics, chunk
indexes, metadata indexes, summary offsets) and the chunk and summary CRCs, as mcap's readers
check them (``validate_crcs=True``); the data-section CRC is 0 (not computed), as mcap's own
Writer leaves it by default.
"""

from __future__ import annotations

import dataclasses
import struct
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["MAGIC", "MSG_HEADER", "COMPRESSIONS", "McapSink", "ArrayMessageIndex", "record_bytes", "chunk_head"]

MAGIC = b"\x89MCAP0\r\n"
MSG_HEADER = 31  # Message record: opcode(1) length(8) channel(2) sequence(4) log(8) publish(8)
COMPRESSIONS = ("none", "zstd", "lz4")
_REC = struct.Struct("<BQHIQQ")  # the Message record header above


def record_bytes(record: McapRecord) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class ArrayMessageIndex(MessageIndex):
    """``mcap.records.MessageIndex`` with its records as an (n, 2) uint64 array (log_time, offset)."""

    def write(self, stream: RecordBuilder) -> None:
        pairs = np.ascontiguousarray(self.records, dtype="<u8").reshape(-1, 2)
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(pairs.nbytes)
        stream.write(pairs.tobytes())
        stream.finish_record()

    @staticmethod
    def read_body(buf: Any, pos: int, end: int) -> tuple[int, np.ndarray]:
        """(channel id, (n, 2) pairs) of the MessageIndex body at buf[pos:end]."""
        cid, nbytes = struct.unpack_from("<HI", buf, pos)
        if 6 + nbytes > end - pos or nbytes % 16:
            raise struct.error("message index entries beyond the record")
        pairs = np.frombuffer(buf, dtype="<u8", count=nbytes // 8, offset=pos + 6)
        return cid, pairs.reshape(-1, 2)


def chunk_head(chunk: Chunk) -> bytes:
    """The bytes of ``chunk``'s record up to its payload: ``record_bytes(chunk) == chunk_head(chunk)
    + chunk.data``. (The record class writes the payload through a BytesIO, two copies of a
    4 MiB payload per chunk; its payload is its last field, so the head is the record of an
    empty chunk with the two lengths, the record's and the payload's, made the full ones.)"""
    head = bytearray(record_bytes(dataclasses.replace(chunk, data=b"")))
    n = len(chunk.data)
    head[1:9] = (int.from_bytes(head[1:9], "little") + n).to_bytes(8, "little")
    head[-8:] = n.to_bytes(8, "little")
    return bytes(head)


# =============================================================================================
# Writing
# =============================================================================================
def _compress(compression: str, raw: bytes) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress(raw)
    if compression == "lz4":
        from lz4.frame import compress

        return compress(raw)
    return raw


class McapSink:
    """Streams one MCAP file: chunked messages, message indexes, the full summary, the footer.

    ``add_message`` buffers one serialized message (~1 us), ``add_records`` appends a block of
    ready Message records with their index; a chunk is written when it holds ``chunk_size``
    bytes or on :meth:`flush_chunk`. Sequence numbers count per channel from 0.
    """

    def __init__(self, fileobj: Any, *, chunk_size: int, compression: str, library: str, profile: str = "ros2") -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be 'none', 'zstd' or 'lz4', not {compression!r}")
        self.f = fileobj
        self.chunk_size = int(chunk_size)
        self.compression = "" if compression == "none" else compression
        self.offset = 0
        self._summary_crc: int | None = None
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk_indexes: list[ChunkIndex] = []
        self.counts: dict[int, int] = {}
        self.start_time = 2**64 - 1
        self.end_time = 0
        self.metadata: list[Metadata] = []
        self._parts: list[Any] = []  # the open chunk's payload pieces
        self._size = 0
        self._index: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        self._buf = bytearray()  # buffered single messages (add_message)
        self._pending: list[tuple[int, int, int]] = []  # (channel, log time, offset in _buf)
        self._write(MAGIC + record_bytes(Header(profile=profile, library=library)))

    def _write(self, data: Any) -> None:
        self.f.write(data)
        self.offset += len(data)
        if self._summary_crc is not None:
            self._summary_crc = zlib.crc32(data, self._summary_crc)

    # -- definitions ---------------------------------------------------------------------
    def add_schema(self, schema_id: int, name: str, encoding: str, data: str) -> None:
        self._hand_over()
        rec = Schema(id=schema_id, data=data.encode("utf-8"), encoding=encoding, name=name)
        self.schemas.append(rec)
        self._write(record_bytes(rec))

    def add_channel(self, channel_id: int, schema_id: int, topic: str, metadata: Mapping[str, str]) -> None:
        self._hand_over()
        rec = Channel(id=channel_id, topic=topic, message_encoding="cdr", metadata=dict(metadata), schema_id=schema_id)
        self.channels.append(rec)
        self.counts[channel_id] = 0
        self._write(record_bytes(rec))

    # -- messages ------------------------------------------------------------------------
    def add_message(self, cid: int, log_time: int, data: bytes) -> None:
        """Buffer one serialized message on channel ``cid`` (log time = publish time) [ns]."""
        seq = self.counts[cid]
        self.counts[cid] = seq + 1
        self._pending.append((cid, log_time, len(self._buf)))
        self._buf += _REC.pack(5, 22 + len(data), cid, seq & 0xFFFFFFFF, log_time, log_time)  # Opcode.MESSAGE
        self._buf += data
        if self._size + len(self._buf) >= self.chunk_size:
            self._hand_over()
            self.flush_chunk()

    def _hand_over(self) -> None:
        """Move the buffered single messages into the open chunk (in order)."""
        if not self._pending:
            return
        arr = np.array(self._pending, dtype=np.int64)
        base = self._size
        self._parts.append(bytes(self._buf))
        self._size += len(self._buf)
        for cid in np.unique(arr[:, 0]):
            sel = arr[:, 0] == cid
            self._note(int(cid), arr[sel, 1], arr[sel, 2] + base)
        self._pending = []
        self._buf = bytearray()

    def _note(self, cid: int, logs: np.ndarray, offs: np.ndarray) -> None:
        self._index.setdefault(cid, []).append((logs, offs))
        self.start_time = min(self.start_time, int(logs.min()))
        self.end_time = max(self.end_time, int(logs.max()))

    def room(self) -> int:
        """Bytes left in the open chunk before it is full."""
        return self.chunk_size - self._size - len(self._buf)

    def add_records(self, block: Any, index: Sequence[tuple[int, np.ndarray, np.ndarray]]) -> None:
        """Append ready Message records; ``index`` holds (channel, log times, offsets in block).

        The caller has numbered them: each channel's sequence starts at ``counts[cid]``; the
        counts are advanced here.
        """
        self._hand_over()
        base = self._size
        data = memoryview(block).cast("B") if isinstance(block, np.ndarray) else block
        self._parts.append(data)
        self._size += len(data)
        for cid, logs, offs in index:
            if len(logs):
                self.counts[cid] += len(logs)
                self._note(cid, np.asarray(logs, dtype=np.int64), np.asarray(offs, dtype=np.int64) + base)
        if self._size >= self.chunk_size:
            self.flush_chunk()

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def flush_chunk(self) -> None:
        """Write the open chunk (and its message indexes), if it holds anything."""
        self._hand_over()
        if not self._size:
            return
        raw = self._parts[0] if len(self._parts) == 1 else b"".join(self._parts)
        logs_all = [np.concatenate([p[0] for p in parts]) for parts in self._index.values()]
        t0 = min(int(v.min()) for v in logs_all)
        t1 = max(int(v.max()) for v in logs_all)
        data = _compress(self.compression, raw)
        chunk_start = self.offset
        chunk = Chunk(
            compression=self.compression,
            data=data,
            message_end_time=t1,
            message_start_time=t0,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        )
        self._write(chunk_head(chunk))
        self._write(data)
        chunk_length = self.offset - chunk_start
        index_offsets: dict[int, int] = {}
        for cid, parts in sorted(self._index.items()):
            logs = np.concatenate([p[0] for p in parts]).astype("<u8")
            offs = np.concatenate([p[1] for p in parts]).astype("<u8")
            if len(logs) > 1 and np.any(logs[1:] < logs[:-1]):
                order = np.argsort(logs, kind="stable")
                logs, offs = logs[order], offs[order]
            index_offsets[cid] = self.offset
            self._write(record_bytes(ArrayMessageIndex(channel_id=cid, records=np.stack([logs, offs], axis=1))))
        self.chunk_indexes.append(
            ChunkIndex(
                chunk_length=chunk_length,
                chunk_start_offset=chunk_start,
                compression=self.compression,
                compressed_size=len(data),
                message_end_time=t1,
                message_index_length=self.offset - chunk_start - chunk_length,
                message_index_offsets=index_offsets,
                message_start_time=t0,
                uncompressed_size=len(raw),
            )
        )
        self._parts, self._size, self._index = [], 0, {}

    def flush(self) -> None:
        """Write the open chunk and hand the bytes to the operating system (a killed process
        leaves the file readable up to here)."""
        self.flush_chunk()
        self.f.flush()

    # -- the end ---------------------------------------------------------------------------
    def finish(self) -> None:
        """The last chunk, metadata, DataEnd, the summary with its offsets, and the footer."""
        self.flush_chunk()
        metadata_indexes = []
        for rec in self.metadata:
            start = self.offset
            self._write(record_bytes(rec))
            metadata_indexes.append(MetadataIndex(offset=start, length=self.offset - start, name=rec.name))
        # No data-section CRC (0, as mcap's own Writer by default): every chunk has its CRC and
        # a second pass over the whole file would cost as much again.
        self._write(record_bytes(DataEnd(data_section_crc=0)))
        summary_start = self.offset
        self._summary_crc = 0
        count = self.message_count
        stats = Statistics(
            attachment_count=0,
            channel_count=len(self.channels),
            channel_message_counts=dict(sorted(self.counts.items())),
            chunk_count=len(self.chunk_indexes),
            message_count=count,
            message_end_time=self.end_time if count else 0,
            message_start_time=self.start_time if count else 0,
            metadata_count=len(self.metadata),
            schema_count=len(self.schemas),
        )
        offsets = []
        for op, records in (
            (Opcode.SCHEMA, self.schemas),
            (Opcode.CHANNEL, self.channels),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.METADATA_INDEX, metadata_indexes),
        ):
            if records:
                start = self.offset
                self._write(b"".join(record_bytes(r) for r in records))
                offsets.append(SummaryOffset(group_opcode=op, group_start=start, group_length=self.offset - start))
        summary_offset_start = self.offset
        self._write(b"".join(record_bytes(r) for r in offsets))
        # The summary CRC covers the summary through the footer's summary_offset_start field.
        head = record_bytes(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=0)
        )[:-4]
        crc = zlib.crc32(head, self._summary_crc)
        self._write(head + struct.pack("<I", crc) + MAGIC)
