"""Small rclpy helpers shared by the nodes (the only place besides the nodes that imports ROS)."""

from __future__ import annotations

import importlib

from rclpy.qos import QoSProfile

from crane_leveling.qos import contract_qos
from crane_sim.io.topics import TopicSpec


def message_class(msgtype: str):
    """'pkg/msg/Name' -> the rclpy message class."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def qos_for(spec: TopicSpec, *, subscriber: bool = False, volatile: bool = False) -> QoSProfile:
    """QoS of a topic of the contract. Subscribers (the recorder) keep a deeper queue so a
    burst in lockstep mode is never dropped; ``volatile`` asks for no history, which also
    matches publishers that offer none (a hardware controller)."""
    return contract_qos(
        spec, depth=max(spec.depth, 1000) if subscriber else spec.depth, volatile=volatile
    )
