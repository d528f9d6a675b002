"""The rclpy executor every node of the graph spins (ROS, no crane_sim)."""

from __future__ import annotations

from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node


def make_executor() -> Executor:
    """rclpy's C++ EventsExecutor where available (rclpy >= Jazzy), else the
    SingleThreadedExecutor. The events executor dispatches each ready callback from C++
    instead of rebuilding a wait set in Python on every spin: a fraction of the CPU per
    message, which in a lockstep graph on a loaded machine is the loop's pace."""
    try:
        from rclpy.experimental.events_executor import EventsExecutor
    except ImportError:  # rclpy before Jazzy
        return SingleThreadedExecutor()
    return EventsExecutor()


def spin(node: Node) -> None:
    """``rclpy.spin(node)`` on :func:`make_executor`'s executor, until shutdown."""
    executor = make_executor()
    executor.add_node(node)
    try:
        # spin_once in a loop: the EventsExecutor's own spin() (rclpy 9.1) busy-waits
        # without dispatching anything
        while node.context.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.remove_node(node)
