"""Bag I/O speed: naive per-message rosbags vs tire_enveloping.io's fast paths, side by side.

    .venv/bin/python benchmarks/bench_bag_io.py [--poses N] [--repeat R]

Read: a measurement bag (/road_profile, /wheel_center, /measured_force) into pose, time and
force arrays: rosbags' AnyReader + deserialize per message, vs ``read_run``. Reported as
poses per second (each pose is two messages).
Write: the replay output, three messages per pose (/effective_road_plane, /vertical_force,
/enveloping_state): rosbags' Writer + ``serialize_cdr`` per message, vs
``BagWriter.write_series``. Reported as messages per second.
Best of R repeats; the ratios are fast / naive.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tire_enveloping.io import msgtypes
from tire_enveloping.io import (
    EFFECTIVE_ROAD_PLANE,
    EFFECTIVE_ROAD_PLANE_TYPE,
    ENVELOPING_STATE,
    ENVELOPING_STATE_TYPE,
    VERTICAL_FORCE,
    WRENCH_STAMPED,
    BagWriter,
    read_run,
    seconds_to_ns,
    typestore,
    write_run,
)


def make_run(n: int) -> dict:
    t = 1.0 + np.arange(n) * 1e-3
    x = np.linspace(-1.0, 1.0, n)
    return {
        'x': x,
        'z': 0.28 + 0.01 * np.sin(x),
        't': t,
        'fz': 4400.0 + 100.0 * np.cos(x),
        'profile': (np.array([-2.0, 0.0, 0.05, 0.1, 2.0]), np.array([0.0, 0.0, 0.01, 0.0, 0.0])),
    }


def naive_read(path: Path) -> tuple[np.ndarray, ...]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    xs, zs, tp, fz, tf = [], [], [], [], []
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for conn, _ts, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/wheel_center':
                xs.append(msg.pose.position.x)
                zs.append(msg.pose.position.z)
                tp.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            elif conn.topic == '/measured_force':
                fz.append(msg.wrench.force.z)
                tf.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    return np.array(xs), np.array(zs), np.array(tp), np.array(fz), np.array(tf)


def outputs(n: int) -> tuple[np.ndarray, dict]:
    stamps = seconds_to_ns(1.0 + np.arange(n) * 1e-3)
    v = np.linspace(0.0, 1.0, n)
    topics = {
        EFFECTIVE_ROAD_PLANE: (
            EFFECTIVE_ROAD_PLANE_TYPE,
            {
                'x': v,
                'height': v * 0.01,
                'slope': v * 0.1,
                'curvature': v,
                'deflection': v * 0.02,
                'contact_half_length': 0.05 + v,
                'tandem_base': 0.3 + v,
                'front_cam_z': v,
                'rear_cam_z': -v,
            },
        ),
        VERTICAL_FORCE: (WRENCH_STAMPED, {'wrench.force.z': 4400.0 * v}),
        ENVELOPING_STATE: (
            ENVELOPING_STATE_TYPE,
            {
                'fz': 4400.0 * v,
                'fz_symmetric': 4300.0 * v,
                'stiffness': 2e5 + v,
                'cycle_count': v,
                'stiffness_scale': 1.9e5 + v,
            },
        ),
    }
    return stamps, topics


def naive_write(path: Path, stamps: np.ndarray, topics: dict) -> int:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    count = 0
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, m, typestore=store) for t, (m, _c) in topics.items()}
        Header = store.types['std_msgs/msg/Header']
        Time = store.types['builtin_interfaces/msg/Time']
        for i, stamp in enumerate(stamps.tolist()):
            sec, nsec = divmod(stamp, 1_000_000_000)
            for topic, (msgtype, cols) in topics.items():
                values = {k: float(v[i]) for k, v in cols.items()}
                header = Header(stamp=Time(sec=sec, nanosec=nsec), frame_id='road')
                if msgtype == WRENCH_STAMPED:
                    msg = msgtypes.build_msg(
                        store, msgtype, {'header': header, 'wrench': {'force': {'z': values['wrench.force.z']}}}
                    )
                else:  # (build_msg fills the fields not given: the 3D plane's)
                    msg = msgtypes.build_msg(store, msgtype, {'header': header, **values})
                writer.write(conns[topic], stamp, store.serialize_cdr(msg, msgtype))
                count += 1
    return count


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--poses', type=int, default=100_000)
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    n = args.poses
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run = make_run(n)
        bag = tmp / 'meas.mcap'
        write_run(bag, run)
        ref = naive_read(bag)
        fast = read_run(bag)
        assert np.array_equal(ref[0], fast.x) and np.array_equal(ref[3], fast.fz)
        t_naive = best(lambda: naive_read(bag), args.repeat)
        t_fast = best(lambda: read_run(bag), args.repeat)
        print(f'read  {n} poses ({2 * n + 1} messages, {bag.stat().st_size / 1e6:.1f} MB):')
        print(f'  naive rosbags AnyReader+deserialize : {n / t_naive:12,.0f} poses/s')
        print(f'  fast read_run                       : {n / t_fast:12,.0f} poses/s')
        print(f'  ratio                               : {t_naive / t_fast:12.1f} x')

        stamps, topics = outputs(n)
        counter = iter(range(10**6))

        def naive() -> None:
            naive_write(tmp / f'naive{next(counter)}', stamps, topics)

        def fast_write() -> None:
            with BagWriter(tmp / f'fast{next(counter)}') as w:
                w.write_series(stamps, topics)

        t_naive = best(naive, args.repeat)
        t_fast = best(fast_write, args.repeat)
        m = 3 * n
        print(f'write {n} poses x 3 outputs ({m} messages):')
        print(f'  naive rosbags serialize+Writer      : {m / t_naive:12,.0f} messages/s')
        print(f'  fast BagWriter.write_series         : {m / t_fast:12,.0f} messages/s')
        print(f'  ratio                               : {t_naive / t_fast:12.1f} x')


if __name__ == '__main__':
    main()
