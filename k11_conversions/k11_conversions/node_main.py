"""The Jazzy main() idiom, once for every K11 node, and the executor they share.

Why not ``rclpy.spin(node)``: measured on this rclpy (7.1.6 wheel), the
single-threaded executor rebuilds its wait set on every spin (about 0.3 ms per
wake-up for a node with a dozen endpoints), and ``EventsExecutor.spin()``
without a timeout busy-loops at ~100 % CPU and ignores SIGTERM. The events
executor driven by ``spin_once(timeout_sec=...)`` delivers every callback at a
third to half the CPU and idles at <1 %.
"""
from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Callable, List, Optional, Sequence, Type

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .params import ParameterError, check_params_files, params_files

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

SPIN_TIMEOUT_S = 1.0


def make_executor(context: Optional[Context] = None) -> Executor:
    """rclpy's EventsExecutor where this rclpy has it, else the single-threaded one."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # an rclpy without the experimental executor
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def spin_until_shutdown(executor: Executor, context: Optional[Context] = None,
                        done: Optional[Callable[[], bool]] = None) -> None:
    """spin_once with a timeout until shutdown (or ``done()``): never ``spin()``."""
    ok = (lambda: rclpy.ok(context=context)) if context is not None else rclpy.ok
    while ok() and not (done is not None and done()):
        try:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        except RuntimeError:
            # This rclpy's events executor can raise from its C++ side when the
            # context is shut down (SIGINT/SIGTERM) mid-dispatch; that is the
            # end of spinning, not an error. Anything else is.
            if ok():
                raise
            break


def quiet_publisher() -> PublisherEventCallbacks:
    """Event callbacks for a busy publisher: none (the defaults add one waitable each)."""
    return PublisherEventCallbacks(use_default_callbacks=False)


def quiet_subscription() -> SubscriptionEventCallbacks:
    """Event callbacks for a busy subscription: none."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)


def run_nodes(node_factories: Sequence[Callable[..., Node]], logger_name: str,
              args: Optional[List[str]] = None,
              on_start: Optional[Callable[[List[Node]], Optional[int]]] = None,
              on_stop: Optional[Callable[[List[Node], str], None]] = None) -> int:
    """Init, construct every node (factories called in order, each may take the
    nodes built before it), spin them on one events executor until Ctrl-C
    (KeyboardInterrupt) or SIGTERM (ExternalShutdownException), clean up.

    ``on_start(nodes) -> int | None``: called before spinning (a lifecycle node's
    autostart); a non-zero code ends the process with it. ``on_stop(nodes, why)``:
    called before the nodes are destroyed, ``why`` naming what ended the spin (a
    hardware node stops the rover here). A node that cannot start because of a
    parameter logs which one and the process exits with code 2. Returns the
    exit code.
    """
    rclpy.init(args=args)
    nodes = []
    executor = None
    code = 0
    why = 'exit'
    try:
        for factory in node_factories:
            nodes.append(factory(*nodes))
        # A params file none of whose entries names a node of this process would be
        # ignored by rcl without a word: refuse it (exit 2, naming the file).
        check_params_files([n.get_fully_qualified_name() for n in nodes],
                           params_files(sys.argv if args is None else args))
        if on_start is not None:
            code = on_start(nodes) or 0
        if code == 0:
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            spin_until_shutdown(executor)
            why = 'shutdown (SIGTERM or SIGINT)'
    except ParameterError as exc:
        rclpy.logging.get_logger(logger_name).fatal(f'cannot start: {exc}')
        code = 2
    except KeyboardInterrupt:
        why = 'SIGINT'
    except ExternalShutdownException:
        why = 'shutdown (SIGTERM or SIGINT)'
    finally:
        if on_stop is not None and nodes:
            on_stop(nodes, why)
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    if code == 2:
        raise SystemExit(2)
    return code


def run_node(node_class: Type[Node], logger_name: str, args: Optional[List[str]] = None) -> int:
    """run_nodes for a single node class."""
    return run_nodes([node_class], logger_name, args)
