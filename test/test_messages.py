"""tire_enveloping_msgs: the generated types match CONTRACT.md and travel over real DDS.

Each DDS test has its own rclpy.Context on a random domain and its own topic names, so
parallel runs on one machine do not see each other.
"""

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from std_msgs.msg import Header
from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState, RoadProfile, RoadSurface

from dds_helpers import spin_until, unique_topic

pytestmark = pytest.mark.timeout(60)


# CONTRACT.md, "Node topics": road_profile is reliable, transient local, depth 1.
ROAD_PROFILE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Field names and types, in order, as CONTRACT.md defines them.
CONTRACT_FIELDS = {
    RoadProfile: {'header': 'std_msgs/Header', 'x': 'sequence<double>', 'z': 'sequence<double>'},
    EffectiveRoadPlane: {
        'header': 'std_msgs/Header',
        'x': 'double',
        'height': 'double',
        'slope': 'double',
        'curvature': 'double',
        'deflection': 'double',
        'contact_half_length': 'double',
        'tandem_base': 'double',
        'front_cam_z': 'double',
        'rear_cam_z': 'double',
        # "3D roads, the full pose and the contact force": appended, the old fields unchanged
        'y': 'double',
        'heading': 'double',
        'inclination': 'double',
        'banking': 'double',
        'normal_x': 'double',
        'normal_y': 'double',
        'normal_z': 'double',
        'row_heights': 'sequence<double>',
    },
    RoadSurface: {
        'header': 'std_msgs/Header',
        'origin_x': 'double',
        'origin_y': 'double',
        'resolution_x': 'double',
        'resolution_y': 'double',
        'size_x': 'uint32',
        'size_y': 'uint32',
        'z': 'sequence<double>',
    },
    EnvelopingState: {
        'header': 'std_msgs/Header',
        'fz': 'double',
        'fz_symmetric': 'double',
        'stiffness': 'double',
        'cycle_count': 'double',
        'stiffness_scale': 'double',
    },
}


def _header(sec=12, nanosec=345_678_901, frame_id='road'):
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def make_road_profile():
    return RoadProfile(
        header=_header(),
        x=[-1.0, 0.0, 0.05, 0.1, 0.15, 2.5],
        z=[0.0, 0.0, 0.01, 0.01, 0.0, -1e-6],
    )


def make_effective_road_plane():
    return EffectiveRoadPlane(
        header=_header(sec=3, nanosec=7),
        x=0.1234,
        height=0.0051,
        slope=-0.0314,
        curvature=-2.5,
        deflection=0.0217,
        contact_half_length=0.0842,
        tandem_base=0.0637,
        front_cam_z=0.2548,
        rear_cam_z=0.2550,
        y=-0.75,
        heading=0.5236,
        inclination=-0.02,
        banking=0.031,
        normal_x=0.0307,
        normal_y=-0.0274,
        normal_z=0.99915,
        row_heights=[0.0049, 0.0051, 0.0053],
    )


def make_road_surface():
    return RoadSurface(
        header=_header(sec=5, nanosec=9),
        origin_x=-1.0,
        origin_y=-0.5,
        resolution_x=0.01,
        resolution_y=0.02,
        size_x=3,
        size_y=2,
        z=[0.0, 0.001, 0.002, 0.003, 0.004, 0.005],
    )


def make_enveloping_state():
    return EnvelopingState(
        header=_header(sec=4, nanosec=8),
        fz=4400.0,
        fz_symmetric=4350.5,
        stiffness=2.1e5,
        cycle_count=3.0,
        stiffness_scale=198120.0,
    )


def assert_same(got, sent):
    """Field by field: float arrays come back as array.array, so compare as lists."""
    assert type(got) is type(sent)
    for name in sent.get_fields_and_field_types():
        a, b = getattr(got, name), getattr(sent, name)
        if name == 'header':
            assert (a.stamp.sec, a.stamp.nanosec, a.frame_id) == (b.stamp.sec, b.stamp.nanosec, b.frame_id)
        elif isinstance(b, (float, int)):
            assert a == b, name
        else:
            assert list(a) == list(b), name


# --- the types ----------------------------------------------------------------------------


@pytest.mark.parametrize('msg_type', list(CONTRACT_FIELDS), ids=lambda t: t.__name__)
def test_fields_match_contract(msg_type):
    assert msg_type.get_fields_and_field_types() == CONTRACT_FIELDS[msg_type]


@pytest.mark.parametrize(
    'make',
    [make_road_profile, make_effective_road_plane, make_enveloping_state, make_road_surface],
    ids=lambda f: f.__name__[5:],
)
def test_build_and_serialisation_round_trip(make):
    sent = make()
    data = serialize_message(sent)
    assert isinstance(data, bytes) and len(data) > 0
    assert_same(deserialize_message(data, type(sent)), sent)


def test_exec_depends_import():
    import diagnostic_msgs.msg
    import geometry_msgs.msg
    import std_srvs.srv

    assert diagnostic_msgs.msg.DiagnosticArray and geometry_msgs.msg.PoseStamped
    assert geometry_msgs.msg.WrenchStamped and std_srvs.srv.Trigger


def test_road_profile_field_types_are_checked():
    with pytest.raises((AssertionError, TypeError)):
        RoadProfile(x=['not a number'])


# --- over DDS -----------------------------------------------------------------------------


@pytest.mark.dds
def test_road_profile_reaches_late_transient_local_subscriber(ctx):
    """Published before any subscriber exists; a late TRANSIENT_LOCAL subscriber gets it."""
    topic = unique_topic('road_profile')
    sent = make_road_profile()
    pub_node = rclpy.create_node('profile_pub', context=ctx)
    sub_node = None
    executor = SingleThreadedExecutor(context=ctx)
    try:
        pub = pub_node.create_publisher(RoadProfile, topic, ROAD_PROFILE_QOS)
        executor.add_node(pub_node)
        pub.publish(sent)
        executor.spin_once(timeout_sec=0.2)

        got = []
        sub_node = rclpy.create_node('profile_sub', context=ctx)
        sub_node.create_subscription(RoadProfile, topic, got.append, ROAD_PROFILE_QOS)
        executor.add_node(sub_node)
        assert spin_until(executor, lambda: got), 'late subscriber received nothing'
        assert len(got) == 1
        assert_same(got[0], sent)
    finally:
        executor.shutdown()
        if sub_node is not None:
            sub_node.destroy_node()
        pub_node.destroy_node()


@pytest.mark.dds
def test_effective_road_plane_round_trip(ctx):
    topic = unique_topic('effective_road_plane')
    sent = make_effective_road_plane()
    pub_node = rclpy.create_node('plane_pub', context=ctx)
    sub_node = rclpy.create_node('plane_sub', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    try:
        got = []
        sub_node.create_subscription(EffectiveRoadPlane, topic, got.append, OUTPUT_QOS)
        pub = pub_node.create_publisher(EffectiveRoadPlane, topic, OUTPUT_QOS)
        executor.add_node(pub_node)
        executor.add_node(sub_node)
        # Volatile: publish only once the subscriber is matched, else the message is lost.
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0), 'no match'
        pub.publish(sent)
        assert spin_until(executor, lambda: got), 'subscriber received nothing'
        assert_same(got[0], sent)
    finally:
        executor.shutdown()
        sub_node.destroy_node()
        pub_node.destroy_node()
