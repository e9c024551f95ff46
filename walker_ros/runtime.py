"""The walker processes' runtime: the executor, Ctrl-C and the ``main()`` of a Jazzy node.

:func:`run_node` is every node's ``main``; :func:`rclpy_session` is the init ... shutdown that it and a
composed graph (trials.graph) share; :func:`own_loop` is the spin of a node that runs its own loop (the
bridges' lockstep and bus cycle).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from walker_config import ParamError

from .node import WalkerNode

__all__ = ["executor_kind", "make_executor", "own_loop", "rclpy_session", "run_node", "spin_until_shutdown"]


def own_loop(node, executor) -> None:
    """``run_node``'s ``spin`` for a node that runs its own loop (``node.spin_once(executor)``: the
    bridges' lockstep and bus cycle, which never run inside a callback)."""
    while rclpy.ok():
        node.spin_once(executor)


def executor_kind() -> str:
    """``WALKER_EXECUTOR``: ``events`` (the default) or ``single``; ValueError naming anything else."""
    choice = os.environ.get("WALKER_EXECUTOR", "events")
    if choice not in ("events", "single"):
        raise ValueError(f"WALKER_EXECUTOR={choice!r}: use 'events' (the default) or 'single'")
    return choice


def make_executor(context=None) -> Executor:
    """The executor every walker process runs its nodes on: rclpy's EventsExecutor, or the
    SingleThreadedExecutor with ``WALKER_EXECUTOR=single``.

    The EventsExecutor runs the wait and the dispatch in C++; the SingleThreadedExecutor rebuilds its
    wait set in Python on every callback, which on this graph was most of a sample's cost (the graph at
    500 Hz: sensor->command p50 4.8 ms on it, 1.5 ms on the EventsExecutor; bench/bench_graph_latency.py).
    """
    if executor_kind() == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def spin_until_shutdown(executor: Executor, context=None) -> None:
    """Spin until the context shuts down (Ctrl-C, SIGTERM, ``rclpy.shutdown``).

    In rclpy 7.1.6 (the PyPI Jazzy wheel) ``EventsExecutor.spin()`` never returns on SIGINT or SIGTERM,
    whose handlers only shut the context down; ``spin_once`` with a timeout does return, and then
    raises ExternalShutdownException, so this loop stops within 0.1 s on either executor.
    """
    while rclpy.ok(context=context):
        executor.spin_once(timeout_sec=0.1)


@contextlib.contextmanager
def rclpy_session(args: list[str] | None = None):
    """``rclpy.init(args)`` ... ``rclpy.try_shutdown()``, in which Ctrl-C (SIGINT) stops the process's
    nodes between two callbacks, never inside one, and never cuts their stop short. Yields whether
    start-up got as far as rclpy's signal handler (False: a Ctrl-C ended it before; return at once).

    rclpy's handler, in from the end of ``rclpy.init``, shuts the context down, which ends the spin at
    the next callback boundary (and every node's own loop, which checks ``rclpy.ok()``), and then calls
    the handler it found: Python's default for SIGINT, which raises KeyboardInterrupt wherever the main
    thread is. Inside a bag write that left a partial record in the MCAP chunk, a file rosbags cannot
    read (once in about a hundred recorder stops under bench/bench_graph_latency.py --interleave); a
    second Ctrl-C inside a bridge's ``destroy_node`` would skip the disable frames of the motors not yet
    sent. So from then on Python's handler does nothing, and rclpy's shutdown is all a SIGINT does.
    Before it, while ``rcl_init`` runs, Python's handler still raises: that is the only thing a Ctrl-C
    there can stop. Python's own is put back at the end. (A process started with SIGINT ignored keeps
    it ignored; SIGTERM, whose Python default is not a Python handler, never raised.)"""
    previous = signal.getsignal(signal.SIGINT)
    quiet = previous is signal.default_int_handler
    started = False

    def on_sigint(signum, frame) -> None:
        if not started:
            previous(signum, frame)  # KeyboardInterrupt: start-up ends here

    if quiet:
        signal.signal(signal.SIGINT, on_sigint)
    try:
        try:
            rclpy.init(args=args)
            started = True
        except KeyboardInterrupt:
            pass
        yield started
    finally:
        rclpy.try_shutdown()
        if quiet:
            signal.signal(signal.SIGINT, previous)


def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             spin: Callable[[Node, Executor], None] | None = None) -> int:
    """Jazzy ``main()``: init, spin, clean shutdown on Ctrl-C / SIGTERM / external shutdown; returns the
    exit status (2 for a parameter error, named; the node's ``exit_status`` if it has one, e.g. the
    recorder's 1 after a full disk). ``spin(node, executor)`` replaces ``executor.spin()``
    for a node that runs its own loop (the bridges' lockstep). Ctrl-C: :func:`rclpy_session`.

    Executor: :func:`make_executor` (the EventsExecutor unless ``WALKER_EXECUTOR=single``), spun by
    :func:`spin_until_shutdown`.
    """
    with rclpy_session(args) as started:
        if not started:
            return 0
        node = None
        try:
            try:
                node = factory()
            except ParamError as err:
                print(f"parameter error: {err}", file=sys.stderr)
                return 2
            if isinstance(node, WalkerNode):
                node.apply_realtime()
            try:
                executor = make_executor()
            except ValueError as err:
                print(f"environment error: {err}", file=sys.stderr)
                return 2
            executor.add_node(node)
            if spin is None:
                spin_until_shutdown(executor)
            else:
                spin(node, executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RuntimeError:
            # rclpy 7.1.6 can fail to take a message that arrives while SIGINT shuts the context down
            # ("Unable to convert call argument"), and a node's own loop can meet the context shut down
            # between rclpy.ok() and the executor's wait; only then is it part of a clean stop
            if rclpy.ok():
                raise
        finally:
            if node is not None:
                node.destroy_node()
        return int(getattr(node, "exit_status", 0) or 0)  # a node that ended its work early says so
