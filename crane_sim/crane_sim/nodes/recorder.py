"""Recorder node: writes every topic of its namespace (default /crane/*: the contract's
topics, crane_msgs.contract), /clock and /rosout to a rosbag2 MCAP bag, under their full names.

Messages are stored as the serialized bytes received (``raw=True`` subscriptions), so the bag
holds exactly what crossed the wire. The bag is closed completely (MCAP summary and
metadata.yaml) at shutdown, on SIGINT and on SIGTERM.

Parameters:
  output (string, required): bag directory to create (must not exist).
  topics (string[]): topic names or fnmatch patterns; known topics of the contract are
      subscribed at start-up, patterns through discovery.
"""

from __future__ import annotations

import fnmatch
import signal
import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from crane_sim.io.bag import BagError, BagWriter, offered_qos
from crane_sim.io.msgtypes import contract_types, typestore
from crane_sim.io.topics import ALL_TOPICS, BY_NAME, BY_RELATIVE_NAME, DEFAULT_NAMESPACE
from crane_sim.nodes.ros import message_class, qos_for

DISCOVERY_PERIOD = 0.2  # s


class Recorder(Node):
    def __init__(self):
        # The graph's topics resolve in this namespace (default /crane; -r __ns:=...).
        super().__init__("recorder", namespace=DEFAULT_NAMESPACE)
        namespace = self.get_namespace().rstrip("/")
        self.declare_parameter(
            "output",
            "",
            ParameterDescriptor(
                description="bag directory to create (rosbag2, storage mcap); must not exist"
            ),
        )
        self.declare_parameter(
            "topics",
            [s.relative_name for s in ALL_TOPICS] + [f"{namespace}/*"],
            ParameterDescriptor(
                description="topic names (relative: in this "
                "node's namespace) or fnmatch patterns of "
                "full names to record"
            ),
        )
        output = self.get_parameter("output").value
        if not output:
            raise BagError("recorder: parameter 'output' (bag directory) is required")
        self.patterns = [p for p in self.get_parameter("topics").value if p]
        self.bag = BagWriter(output)
        self.subscribed: set[str] = set()
        for topic in self.patterns:
            # a contract topic: by its relative name, or its full name in the default namespace
            spec = BY_RELATIVE_NAME.get(topic) or BY_NAME.get(topic)
            if spec is not None:
                self._subscribe(
                    spec.resolve(namespace),
                    spec.msgtype,
                    qos_for(spec, subscriber=True),
                    offered_qos(spec),
                )
        self.create_timer(DISCOVERY_PERIOD, self._discover)
        self.get_logger().info(f"recording to {output}")

    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile, offered=None) -> None:
        """Record ``topic`` (a full name); ``offered``: the QoS the bag says was offered."""
        if topic in self.subscribed:
            return
        try:
            cls = message_class(msgtype)
            if msgtype not in contract_types().definitions:  # the full store for others
                typestore().generate_msgdef(msgtype, ros_version=2)
        except Exception as exc:  # a type we cannot describe in the bag: skip, say so
            self.get_logger().warning(f"not recording {topic} [{msgtype}]: {exc}")
            self.subscribed.add(topic)
            return
        self.bag.add_topic(topic, msgtype, offered)
        self.create_subscription(
            cls,
            topic,
            lambda raw, t=topic: self._on_message(t, raw),
            qos,
            raw=True,
            event_callbacks=SubscriptionEventCallbacks(
                matched=lambda info, t=topic: self._on_matched(t, info)
            ),
        )
        self.subscribed.add(topic)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed or not types:
                continue
            if any(fnmatch.fnmatchcase(topic, p) for p in self.patterns):
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:
                    continue
                # Adapt to the publishers like rosbag2 does: reliable/transient-local only
                # when every publisher offers it.
                reliable = all(
                    i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos
                )
                latched = all(
                    i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
                )
                qos = QoSProfile(
                    depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE
                    if reliable
                    else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL
                    if latched
                    else DurabilityPolicy.VOLATILE,
                )
                self._subscribe(topic, types[0], qos)

    def _on_matched(self, topic: str, info) -> None:
        # `crane-sim run` starts the plant only once these lines show the recorder matched
        # to the controller's topics, so no setpoint is published before it is recorded.
        print(
            f"recorder: matched {topic} publishers={info.current_count}",
            file=sys.stderr,
            flush=True,
        )

    def _on_message(self, topic: str, raw: bytes) -> None:
        self.bag.write(topic, self.get_clock().now().nanoseconds, raw)

    def close(self) -> None:
        self.bag.close()
        counts = ", ".join(f"{t}={n}" for t, n in sorted(self.bag.counts.items()))
        print(f"recorder: bag {self.bag.path} closed ({counts})", file=sys.stderr, flush=True)


def main(args=None) -> int:
    rclpy.init(args=args)
    # SIGTERM ends the spin like SIGINT does, so the bag is always closed.
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    recorder = None
    try:
        recorder = Recorder()
        rclpy.spin(recorder)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BagError as err:
        print(f"recorder: error: {err}", file=sys.stderr)
        return 2
    finally:
        if recorder is not None:
            recorder.close()
            recorder.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
