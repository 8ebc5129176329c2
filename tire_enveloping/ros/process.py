"""A console script's process: params-file checks, ``rclpy.init``, the executor, spin, teardown.

:func:`main`: ``rclpy.init(args=argv)``, the node, then ``spin_once`` in a loop until the
context shuts down; Ctrl-C (SIGINT) and SIGTERM end it with status 0 and no traceback;
bad parameters end it with status 2. The loop instead of ``executor.spin()``: rclpy 7.1.6's
``EventsExecutor.spin()`` busy-waits on a full core and ignores SIGINT/SIGTERM, while its
``spin_once(timeout)`` sleeps and raises on shutdown like the other executors.
"""

from __future__ import annotations

import gc
import sys
from pathlib import Path
from typing import Any, Callable, Iterable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .settings import StartupError


def make_executor(kind: str, context: rclpy.context.Context | None = None) -> Any:
    """The executor named by ``node.executor`` (falls back to single_threaded)."""
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # pragma: no cover - rclpy without the EventsExecutor
            pass
    return SingleThreadedExecutor(context=context)


def spin(executor: Any, context: rclpy.context.Context) -> None:
    """Spin until the context shuts down (Ctrl-C, SIGTERM, rclpy.shutdown).

    A loop of ``spin_once`` with a timeout rather than ``executor.spin()``: rclpy 7.1.6's
    EventsExecutor.spin() busy-waits (a full core) and never returns on SIGINT/SIGTERM,
    while its spin_once(timeout) sleeps and raises on shutdown like the other executors.
    """
    while context.ok():
        executor.spin_once(timeout_sec=1.0)


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def check_params_files(args: Iterable[str]) -> None:
    """Every ``--params-file`` exists and is YAML (else rcl fails with two lines of C paths)."""
    import yaml

    args = list(args)
    for flag, path in zip(args, args[1:]):
        if flag != "--params-file":
            continue
        try:
            text = Path(path).read_text()
        except OSError as e:
            raise StartupError(f"--params-file {path}: {e.strerror or e}") from None
        try:
            yaml.safe_load(text)
        except yaml.YAMLError as e:
            where = getattr(e, "problem_mark", None)
            at = f" (line {where.line + 1})" if where is not None else ""
            raise StartupError(
                f"--params-file {path}: not valid YAML{at}: {getattr(e, 'problem', None) or _first_line(e)}"
            ) from None


def run_process(prog: str, argv: list[str] | None, build: Callable[[list[str]], tuple[Node, list[Node], str]]) -> int:
    """A console script's life: check the params files, ``rclpy.init``, ``build`` the nodes
    ((root node, every node, executor kind); StartupError: one line, status 2), spin until
    Ctrl-C / SIGTERM / shutdown (status 0, no traceback), tear down."""
    args = sys.argv if argv is None else argv
    try:
        check_params_files(args)
    except StartupError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args)
    except Exception as e:  # e.g. an unreadable --params-file
        print(f"{prog}: error: {_first_line(e)}", file=sys.stderr)
        return 2
    root: Node | None = None
    try:
        try:
            root, nodes, kind = build(args)
        except StartupError as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            return 2
        executor = make_executor(kind)
        for n in nodes:
            executor.add_node(n)
        gc.collect()
        gc.freeze()  # start-up objects are never scanned again by the cyclic GC (shorter pauses)
        spin(executor, root.context)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if root is not None:
            try:
                root.destroy_node()
            except Exception:  # pragma: no cover - already torn down by the shutdown
                pass
        rclpy.try_shutdown()
    return 0
