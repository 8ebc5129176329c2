"""tire_enveloping.io.codec: the hand-written CDR is rclpy's, byte for byte, and travels over DDS.

Encoders: WrenchStamped, EnvelopingState, EffectiveRoadPlane (the node; with its
variable-length row_heights), PoseStamped (the rigid-ring peer), RoadSurface and RoadProfile;
decoders of each, and decode(encode(x)) == x for any x (hypothesis).

rclpy's serialiser (Fast CDR) leaves the 0..7 alignment bytes between frame_id's NUL and the
first float64 (and between a sequence's count and its float64 elements) uninitialised
(leftovers of an earlier buffer), so the comparison is: same length, every other byte
identical, our padding zero, and rclpy deserialises our bytes to the message. (With an empty
sequence rclpy returns a few junk bytes more than the message; those are compared as padding.) The DDS test follows test/test_messages.py: its own rclpy.Context on a random
domain and unique topic names.
"""

import math
import random
import string
import struct

import numpy as np
import pytest
import rclpy
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message, serialize_message

from geometry_msgs.msg import PoseStamped, WrenchStamped
from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState, RoadProfile, RoadSurface

from tire_enveloping.io import codec as cdr
from tire_enveloping.io.names import PLANE_SCALAR_FIELDS, POSE_FIELDS, STATE_FIELDS, WRENCH_FIELDS
from tire_enveloping.ros.node import OUTPUT_QOS, wheel_center_qos

from dds_helpers import spin_until, unique_topic

pytestmark = pytest.mark.timeout(60)

FRAME_LENGTHS = [*range(10), 15, 16, 17, 31, 32, 33, 100]
SAMPLES = 25  # per frame length and message type
PLANE_FIELDS = PLANE_SCALAR_FIELDS
ROW_COUNTS = (0, 1, 2, 7)


# --- helpers ------------------------------------------------------------------------------------
def rand_frame(rng, n):
    return "".join(rng.choice(string.ascii_letters + string.digits + "/_-. ") for _ in range(n))


def rand_float(rng):
    kind = rng.random()
    if kind < 0.1:
        return rng.choice(
            [0.0, -0.0, 1.0, -1.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, -1.7976931348623157e308]
        )
    if kind < 0.3:
        return rng.uniform(-1.0, 1.0) * 10.0 ** rng.randint(-300, 300)
    return rng.uniform(-1e5, 1e5)


def rand_stamp(rng):
    sec = rng.choice([0, -1, 2**31 - 1, -(2**31), rng.randint(-(2**31), 2**31 - 1), rng.randint(-(10**6), 10**6)])
    nanosec = rng.choice([0, 999_999_999, 2**32 - 1, rng.randint(0, 999_999_999)])
    return sec, nanosec


def set_path(msg, dotted, value):
    *parents, leaf = dotted.split(".")
    for p in parents:
        msg = getattr(msg, p)
    setattr(msg, leaf, value)


def get_path(msg, dotted):
    for p in dotted.split("."):
        msg = getattr(msg, p)
    return msg


HEADER_LEAVES = [("header.stamp.sec", "int32"), ("header.stamp.nanosec", "uint32"), ("header.frame_id", "string")]
LEAVES = {  # wire order, as the .msg files define it (the codec's layout of each type)
    WrenchStamped: HEADER_LEAVES + [(f, "float64") for f in WRENCH_FIELDS],
    EnvelopingState: HEADER_LEAVES + [(f, "float64") for f in STATE_FIELDS],
    PoseStamped: HEADER_LEAVES + [(f, "float64") for f in POSE_FIELDS],
    EffectiveRoadPlane: HEADER_LEAVES + [(f, "float64") for f in PLANE_FIELDS] + [("row_heights", "float64[]")],
    RoadSurface: HEADER_LEAVES
    + [(f, "float64") for f in ("origin_x", "origin_y", "resolution_x", "resolution_y")]
    + [("size_x", "uint32"), ("size_y", "uint32"), ("z", "float64[]")],
    RoadProfile: HEADER_LEAVES + [("x", "float64[]"), ("z", "float64[]")],
}


def padding_mask(msg, size):
    """True at every byte of our ``size``-byte serialisation of ``msg`` that no field covers."""
    lengths = []
    for path, typ in LEAVES[type(msg)]:
        if typ == "string":
            lengths.append(len(get_path(msg, path).encode("utf-8")) + 1)
        elif typ.endswith("[]"):
            lengths.append(len(get_path(msg, path)))
    lay = cdr.layout(LEAVES[type(msg)], lengths)
    assert lay.size == size
    covered = np.zeros(size, dtype=bool)
    covered[:4] = True
    for dtype, off in lay.fields.values():
        covered[off : off + np.dtype(dtype).itemsize] = True
    for off, n in lay.strings.values():
        covered[off : off + 4 + n] = True
    for dtype, off, data_off, count in lay.sequences.values():
        covered[off : off + 4] = True
        covered[data_off : data_off + np.dtype(dtype).itemsize * count] = True
    return ~covered


def assert_same_cdr(ours, msg):
    """Our bytes are rclpy's on every byte a field covers, zero elsewhere, and deserialise to
    the message. rclpy's buffer may be longer by junk only when a sequence is empty."""
    theirs = serialize_message(msg)
    assert isinstance(ours, bytes)
    empty_sequence = any(t.endswith("[]") and len(get_path(msg, p)) == 0 for p, t in LEAVES[type(msg)])
    if empty_sequence:
        assert len(ours) <= len(theirs) <= len(ours) + 8
    else:
        assert len(ours) == len(theirs)
    pad = padding_mask(msg, len(ours))
    a = np.frombuffer(ours, dtype=np.uint8)
    b = np.frombuffer(theirs[: len(ours)], dtype=np.uint8)
    assert np.array_equal(a[~pad], b[~pad])
    assert not a[pad].any()
    assert deserialize_message(ours, type(msg)) == msg


def encode_plane_one_row(sec, nanosec, frame, *values):
    """The plane as the 2D node publishes it: one row, row_heights = [height]."""
    return cdr.encode_effective_road_plane(sec, nanosec, frame, *values, (values[1],))


# The encoders of fixed-field messages: (message type, field path prefix, float fields,
# encode(sec, ns, frame, values)).
ENCODERS = {
    "WrenchStamped": (WrenchStamped, "wrench.", WRENCH_FIELDS, cdr.encode_wrench_stamped),
    "EnvelopingState": (EnvelopingState, "", STATE_FIELDS, cdr.encode_enveloping_state),
    "EffectiveRoadPlane": (EffectiveRoadPlane, "", PLANE_FIELDS, encode_plane_one_row),
    "PoseStamped": (PoseStamped, "pose.", POSE_FIELDS, cdr.encode_pose_stamped),
}


def make_msg(typ, prefix, fields, sec, nanosec, frame_id, values):
    msg = typ()
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nanosec
    msg.header.frame_id = frame_id
    for f, v in zip(fields, values):
        set_path(msg, prefix + f, v)
    if typ is EffectiveRoadPlane:
        msg.row_heights = [values[1]]
    return msg


# --- encoders: byte for byte ----------------------------------------------------------------------
@pytest.mark.parametrize("name", list(ENCODERS))
@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_encoder_bytes_equal_rclpy_serialize_message(name, length):
    typ, prefix, fields, encode = ENCODERS[name]
    rng = random.Random(f"{name}-{length}")
    for _ in range(SAMPLES):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        values = [rand_float(rng) for _ in fields]
        ours = encode(sec, nanosec, frame, *values)
        assert_same_cdr(ours, make_msg(typ, prefix, fields, sec, nanosec, frame, values))
        rows = 4 + 4 + 8 if typ is EffectiveRoadPlane else 0  # count, padding, one row
        assert len(ours) == 4 + ((12 + length + 1 + 7) // 8) * 8 + 8 * len(fields) + rows


@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_vertical_force_is_a_wrench_with_only_force_z(length):
    rng = random.Random(length)
    for _ in range(SAMPLES):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        fz = rand_float(rng)
        ours = cdr.encode_vertical_force(sec, nanosec, frame, fz)
        assert ours == cdr.encode_wrench_stamped(sec, nanosec, frame, 0.0, 0.0, fz, 0.0, 0.0, 0.0)
        assert_same_cdr(ours, make_msg(WrenchStamped, "wrench.", ["force.z"], sec, nanosec, frame, [fz]))


@pytest.mark.parametrize("name", list(ENCODERS))
def test_non_finite_values_encode_to_rclpy_bit_patterns(name):
    typ, prefix, fields, encode = ENCODERS[name]
    values = ([math.inf, -math.inf, math.nan] * 6)[: len(fields)]
    ours = encode(5, 6, "road", *values)
    msg = make_msg(typ, prefix, fields, 5, 6, "road", values)
    theirs = serialize_message(msg)
    pad = padding_mask(msg, len(ours))
    a, b = np.frombuffer(ours, dtype=np.uint8), np.frombuffer(theirs, dtype=np.uint8)
    assert len(ours) == len(theirs) and np.array_equal(a[~pad], b[~pad])


@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_pose_encoder_field_by_field_and_round_trip(length):
    """encode_pose_stamped: rclpy deserialises it to the fields given, our decoder inverts it,
    and the default orientation is the identity (what the rigid-ring peer publishes)."""
    rng = random.Random(f"pose-enc-{length}")
    for _ in range(SAMPLES):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        values = [rand_float(rng) for _ in POSE_FIELDS]
        ours = cdr.encode_pose_stamped(sec, nanosec, frame, *values)
        msg = deserialize_message(ours, PoseStamped)
        assert pose_fields(msg) == (sec, nanosec, frame, *values)
        assert cdr.decode_pose_stamped(ours) == (sec, nanosec, frame, *values)
    ours = cdr.encode_pose_stamped(3, 4, "road", 1.5, 0.0, 0.3)
    expected = make_msg(PoseStamped, "pose.", POSE_FIELDS, 3, 4, "road", (1.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0))
    assert_same_cdr(ours, expected)


def test_frame_id_cache_interleaved_and_bounded():
    """Alternating frame ids each keep their own layout; many frame ids do not grow the cache."""
    rng = random.Random(7)
    frames = ["", "a", "road", "rig/road_12345"]
    for i in range(200):
        frame = frames[i % len(frames)]
        v = [rand_float(rng) for _ in STATE_FIELDS]
        assert_same_cdr(
            cdr.encode_enveloping_state(i, i, frame, *v), make_msg(EnvelopingState, "", STATE_FIELDS, i, i, frame, v)
        )
    for i in range(3 * cdr._CACHE_LIMIT):
        cdr.encode_effective_road_plane(0, 0, f"f{i % 40}", *range(16), [0.0] * (i % 9))
    assert len(cdr._PLANE) <= cdr._CACHE_LIMIT


def test_encoder_rejects_out_of_range_stamp_and_non_str_frame():
    with pytest.raises(struct.error):
        cdr.encode_vertical_force(2**31, 0, "road", 1.0)
    with pytest.raises(struct.error):
        cdr.encode_vertical_force(0, -1, "road", 1.0)
    with pytest.raises(TypeError):
        cdr.encode_vertical_force(0, 0, b"road", 1.0)


# --- the variable-length messages ------------------------------------------------------------------
def plane_msg(sec, nanosec, frame, values, rows):
    msg = make_msg(EffectiveRoadPlane, "", PLANE_FIELDS, sec, nanosec, frame, values)
    msg.row_heights = list(rows)
    return msg


@pytest.mark.parametrize("rows", ROW_COUNTS)
@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_plane_with_any_row_count_equals_rclpy_and_decodes_back(rows, length):
    rng = random.Random(f"plane-{rows}-{length}")
    for _ in range(5):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        values = [rand_float(rng) for _ in PLANE_FIELDS]
        heights = [rand_float(rng) for _ in range(rows)]
        ours = cdr.encode_effective_road_plane(sec, nanosec, frame, *values, heights)
        assert_same_cdr(ours, plane_msg(sec, nanosec, frame, values, heights))
        got = cdr.decode_effective_road_plane(ours)
        assert got[:19] == (sec, nanosec, frame, *values) and got[19].tolist() == heights
        theirs = cdr.decode_effective_road_plane(serialize_message(plane_msg(sec, nanosec, frame, values, heights)))
        assert theirs[:19] == got[:19] and theirs[19].tolist() == heights
    # numpy rows encode like a list
    arr = np.array([0.25, -0.5])
    assert cdr.encode_effective_road_plane(1, 2, "road", *range(16), arr) == cdr.encode_effective_road_plane(
        1, 2, "road", *range(16), arr.tolist()
    )


def test_contact_force_is_a_wrench_with_torque_zero():
    ours = cdr.encode_contact_force(3, 4, "road", -12.5, 0.25, 3500.0)
    assert ours == cdr.encode_wrench_stamped(3, 4, "road", -12.5, 0.25, 3500.0, 0.0, 0.0, 0.0)
    assert_same_cdr(
        ours, make_msg(WrenchStamped, "wrench.", ["force.x", "force.y", "force.z"], 3, 4, "road", [-12.5, 0.25, 3500.0])
    )
    assert cdr.decode_wrench_stamped(ours) == (3, 4, "road", -12.5, 0.25, 3500.0, 0.0, 0.0, 0.0)


def surface_msg(sec, nanosec, frame, head, size_x, size_y, z):
    msg = RoadSurface()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    msg.origin_x, msg.origin_y, msg.resolution_x, msg.resolution_y = head
    msg.size_x, msg.size_y = size_x, size_y
    msg.z = list(z)
    return msg


@pytest.mark.parametrize("length", FRAME_LENGTHS)
@pytest.mark.parametrize("nodes", [(0, 0), (2, 2), (3, 5)])
def test_road_surface_equals_rclpy_and_decodes_back(length, nodes):
    rng = random.Random(f"surface-{length}-{nodes}")
    sec, nanosec = rand_stamp(rng)
    frame = rand_frame(rng, length)
    head = [rand_float(rng) for _ in range(4)]
    z = [rand_float(rng) for _ in range(nodes[0] * nodes[1])]
    ours = cdr.encode_road_surface(sec, nanosec, frame, *head, *nodes, z)
    msg = surface_msg(sec, nanosec, frame, head, *nodes, z)
    assert_same_cdr(ours, msg)
    for data in (ours, serialize_message(msg)):
        got = cdr.decode_road_surface(data)
        assert got[:9] == (sec, nanosec, frame, *head, *nodes) and got.z.tolist() == z


@pytest.mark.parametrize("length", FRAME_LENGTHS)
@pytest.mark.parametrize("counts", [(0, 0), (0, 1), (1, 0), (2, 3), (6, 6)])
def test_road_profile_equals_rclpy_and_decodes_back(length, counts):
    rng = random.Random(f"profile-{length}-{counts}")
    sec, nanosec = rand_stamp(rng)
    frame = rand_frame(rng, length)
    x = [rand_float(rng) for _ in range(counts[0])]
    z = [rand_float(rng) for _ in range(counts[1])]
    ours = cdr.encode_road_profile(sec, nanosec, frame, x, z)
    msg = RoadProfile()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    msg.x, msg.z = x, z
    assert_same_cdr(ours, msg)
    for data in (ours, serialize_message(msg)):
        got = cdr.decode_road_profile(data)
        assert got[:3] == (sec, nanosec, frame) and got.x.tolist() == x and got.z.tolist() == z


@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_wrench_and_state_decoders_equal_deserialize_message(length):
    rng = random.Random(f"dec-{length}")
    for _ in range(SAMPLES):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        w = [rand_float(rng) for _ in WRENCH_FIELDS]
        v = [rand_float(rng) for _ in STATE_FIELDS]
        data = serialize_message(make_msg(WrenchStamped, "wrench.", WRENCH_FIELDS, sec, nanosec, frame, w))
        assert cdr.decode_wrench_stamped(data) == (sec, nanosec, frame, *w)
        data = serialize_message(make_msg(EnvelopingState, "", STATE_FIELDS, sec, nanosec, frame, v))
        assert cdr.decode_enveloping_state(data) == (sec, nanosec, frame, *v)
        assert cdr.decode_stamp(data) == sec * 1_000_000_000 + nanosec


def test_sequence_decoders_reject_counts_beyond_the_buffer():
    good = cdr.encode_effective_road_plane(1, 2, "road", *range(16), [1.0, 2.0])
    count_at = len(good) - 8 * 2 - 4 - 4
    assert struct.unpack_from("<I", good, count_at) == (2,)
    for bad in (
        good[:-1],
        good[: count_at + 2],
        good[:count_at] + struct.pack("<I", 3) + good[count_at + 4 :],
        good[:count_at] + struct.pack("<I", 2**31) + good[count_at + 4 :],
    ):
        with pytest.raises(ValueError, match="EffectiveRoadPlane"):
            cdr.decode_effective_road_plane(bad)
    surface = cdr.encode_road_surface(0, 0, "r", 0.0, 0.0, 1.0, 1.0, 2, 2, [0.0] * 4)
    with pytest.raises(cdr.CodecError, match="RoadSurface: sequence of 4 float64 beyond the end"):
        cdr.decode_road_surface(surface[:-8])


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)
frames = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=20)
stamps = st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1))


def same(a, b):
    """Equal, NaN equal to NaN (bit patterns are not compared here)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


@settings(max_examples=200, deadline=None)
@given(
    stamp=stamps,
    frame=frames,
    values=st.lists(finite_or_not, min_size=16, max_size=16),
    rows=st.lists(finite_or_not, max_size=60),
)
def test_plane_decode_of_encode_is_the_identity(stamp, frame, values, rows):
    got = cdr.decode_effective_road_plane(cdr.encode_effective_road_plane(*stamp, frame, *values, rows))
    assert got[:3] == (*stamp, frame) and same(got[3:19], values) and same(got[19], rows)


@settings(max_examples=200, deadline=None)
@given(
    stamp=stamps,
    frame=frames,
    pose=st.lists(finite_or_not, min_size=7, max_size=7),
    wrench=st.lists(finite_or_not, min_size=6, max_size=6),
    state=st.lists(finite_or_not, min_size=5, max_size=5),
)
def test_fixed_messages_decode_of_encode_is_the_identity(stamp, frame, pose, wrench, state):
    got = cdr.decode_pose_stamped(cdr.encode_pose_stamped(*stamp, frame, *pose))
    assert got[:3] == (*stamp, frame) and same(got[3:], pose)
    got = cdr.decode_wrench_stamped(cdr.encode_wrench_stamped(*stamp, frame, *wrench))
    assert got[:3] == (*stamp, frame) and same(got[3:], wrench)
    got = cdr.decode_enveloping_state(cdr.encode_enveloping_state(*stamp, frame, *state))
    assert got[:3] == (*stamp, frame) and same(got[3:], state)


@settings(max_examples=100, deadline=None)
@given(
    stamp=stamps,
    frame=frames,
    head=st.lists(finite_or_not, min_size=4, max_size=4),
    sizes=st.tuples(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1)),
    z=st.lists(finite_or_not, max_size=50),
    x=st.lists(finite_or_not, max_size=20),
)
def test_road_surface_and_profile_decode_of_encode_is_the_identity(stamp, frame, head, sizes, z, x):
    got = cdr.decode_road_surface(cdr.encode_road_surface(*stamp, frame, *head, *sizes, z))
    assert got[:3] == (*stamp, frame) and same(got[3:7], head) and got[7:9] == sizes and same(got.z, z)
    got = cdr.decode_road_profile(cdr.encode_road_profile(*stamp, frame, x, z))
    assert got[:3] == (*stamp, frame) and same(got.x, x) and same(got.z, z)


@settings(max_examples=60, deadline=None)
@given(frame=frames, n=st.integers(1, 5), rows=st.integers(0, 4), data=st.data())
def test_column_packing_equals_the_one_message_encoder(frame, n, rows, data):
    """codec.pack (bags) and encode_effective_road_plane (node) write the same bytes."""
    leaves = LEAVES[EffectiveRoadPlane]
    lay = cdr.layout(leaves, [len(frame.encode()) + 1, rows])
    tmpl = cdr.template(lay, {"header.frame_id": frame.encode() + b"\x00"})
    values = np.array(
        data.draw(st.lists(st.lists(finite_or_not, min_size=16 + rows, max_size=16 + rows), min_size=n, max_size=n)),
        dtype=float,
    ).reshape(n, 16 + rows)
    cols = {f: values[:, i] for i, f in enumerate(PLANE_FIELDS)}
    cols["row_heights"] = values[:, 16:]
    cols["header.stamp.sec"] = np.arange(n)
    cols["header.stamp.nanosec"] = 7
    packed = cdr.pack(lay, tmpl, n, cols)
    for i in range(n):
        one = cdr.encode_effective_road_plane(i, 7, frame, *values[i, :16], values[i, 16:])
        assert packed[i].tobytes() == one


# --- pose decoder ---------------------------------------------------------------------------------
def pose_fields(msg):
    st = msg.header.stamp
    return (st.sec, st.nanosec, msg.header.frame_id, *(get_path(msg.pose, f) for f in POSE_FIELDS))


@pytest.mark.parametrize("length", FRAME_LENGTHS)
def test_decoder_equals_deserialize_message(length):
    rng = random.Random(f"pose-{length}")
    for _ in range(SAMPLES):
        sec, nanosec = rand_stamp(rng)
        frame = rand_frame(rng, length)
        values = [rand_float(rng) for _ in POSE_FIELDS]
        data = serialize_message(make_msg(PoseStamped, "pose.", POSE_FIELDS, sec, nanosec, frame, values))
        got = cdr.decode_pose_stamped(data)
        assert got == pose_fields(deserialize_message(data, PoseStamped))
        assert got == (sec, nanosec, frame, *values)
        assert [type(v) for v in got[:3]] == [int, int, str]


def test_decoder_big_endian():
    """Encapsulation 00 00 (CDR big endian), built by hand with the same layout."""
    frame = "road"
    raw = frame.encode() + b"\0"
    values = (1.5, -2.0, 3.25, 0.0, 0.0, 0.70710678, 0.70710678)
    body = struct.pack(">iII", -7, 123, len(raw)) + raw
    body += bytes(-len(body) % 8) + struct.pack(">7d", *values)
    assert cdr.decode_pose_stamped(b"\x00\x00\x00\x00" + body) == (-7, 123, frame, *values)


def test_decoder_rejects_malformed_bytes():
    good = serialize_message(make_msg(PoseStamped, "pose.", POSE_FIELDS, 1, 2, "road", range(7)))
    for bad in (
        good[:-1],
        good[:20],
        good[:4],
        b"",
        b"\x00\x07\x00\x00" + good[4:],
        b"\x01\x01\x00\x00" + good[4:],
        good[:12] + struct.pack("<I", 0) + good[16:],
        good[:12] + struct.pack("<I", 2**32 - 1) + good[16:],
        good[:16] + b"\xff" + good[17:],
    ):
        with pytest.raises(ValueError):
            cdr.decode_pose_stamped(bad)


# --- over DDS -------------------------------------------------------------------------------------


@pytest.mark.dds
def test_published_bytes_arrive_as_the_messages(ctx):
    """publish(our bytes) on the three output types -> ordinary subscribers get equal messages;
    and a raw=True PoseStamped subscription's bytes decode to the published pose."""
    pub_node = rclpy.create_node("cdr_pub", context=ctx)
    sub_node = rclpy.create_node("cdr_sub", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    try:
        frame = "rig/road"
        sec, nanosec = -3, 999_999_999
        cases = []  # (publisher, bytes, expected message, received list)
        for name, (typ, prefix, fields, encode) in ENCODERS.items():
            values = [0.5 + i for i in range(len(fields))]
            topic = unique_topic(name.lower())
            got = []
            sub_node.create_subscription(typ, topic, got.append, OUTPUT_QOS)
            pub = pub_node.create_publisher(typ, topic, OUTPUT_QOS)
            cases.append(
                (
                    pub,
                    encode(sec, nanosec, frame, *values),
                    make_msg(typ, prefix, fields, sec, nanosec, frame, values),
                    got,
                )
            )
        topic = unique_topic("wheel_center")
        raw_got = []
        sub_node.create_subscription(PoseStamped, topic, raw_got.append, wheel_center_qos(), raw=True)
        pose_pub = pub_node.create_publisher(PoseStamped, topic, wheel_center_qos())
        pose_values = (0.25, 0.0, 0.31, 0.0, 0.0, 0.0, 1.0)
        pose = make_msg(PoseStamped, "pose.", POSE_FIELDS, 17, 42, frame, pose_values)
        cases.append((pose_pub, pose, None, raw_got))

        executor.add_node(pub_node)
        executor.add_node(sub_node)
        # Volatile: publish only once every subscriber is matched, else the message is lost.
        assert spin_until(executor, lambda: all(c[0].get_subscription_count() > 0 for c in cases)), "no match"
        for pub, data, _, _ in cases:
            pub.publish(data)
        assert spin_until(executor, lambda: all(c[3] for c in cases)), (
            f"received {[len(c[3]) for c in cases]} of 1 each"
        )
        for _, _, expected, got in cases[:-1]:
            assert len(got) == 1
            assert got[0] == expected
        assert len(raw_got) == 1 and isinstance(raw_got[0], bytes)
        assert cdr.decode_pose_stamped(raw_got[0]) == (17, 42, frame, *pose_values)
    finally:
        executor.shutdown()
        sub_node.destroy_node()
        pub_node.destroy_node()
