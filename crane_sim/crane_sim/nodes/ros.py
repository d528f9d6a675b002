"""Small rclpy helpers shared by the nodes (the only place besides the nodes that imports ROS)."""

from __future__ import annotations

import importlib
from collections.abc import Iterable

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


def fill_rclpy(msg, fields: dict):
    """Copy a nested field dict (``crane_sim.io.messages``) into an rclpy message."""
    from crane_sim.io.messages import Stamp

    for name, value in fields.items():
        if isinstance(value, Stamp):
            target = getattr(msg, name)
            target.sec, target.nanosec = value.sec_nanosec
        elif isinstance(value, dict):
            fill_rclpy(getattr(msg, name), value)
        else:
            setattr(msg, name, value)
    return msg


def to_rclpy(msgtype: str, fields: dict | bytes):
    if isinstance(fields, bytes):  # CDR already (io.markers): rclpy publishes it raw
        return fields
    return fill_rclpy(message_class(msgtype)(), fields)


class ReusedMessages:
    """rclpy messages of ``topics`` made once and refilled for every publication (publish
    serializes at once, so the object is free again when it returns): filling an existing
    message costs a third of building a new one with its nested header and stamp. Only for
    topics whose field dicts always carry the same fields (a refill leaves nothing stale);
    other topics get a new message as :func:`to_rclpy` makes it."""

    def __init__(self, topics: Iterable[TopicSpec]) -> None:
        self._reused = {spec.name: message_class(spec.msgtype)() for spec in topics}

    def convert(self, spec: TopicSpec, fields: dict | bytes):
        msg = self._reused.get(spec.name)
        if msg is None or isinstance(fields, bytes):
            return to_rclpy(spec.msgtype, fields)
        return fill_rclpy(msg, fields)
