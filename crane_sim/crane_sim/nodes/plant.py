"""Plant node: integrates the crane on the scenario's track and publishes the sensors.

Publishes /clock, /crane/inclinometer, /crane/linkage_angle and /crane/state every sample
(stamped with the sample time), /crane/wind too when the scenario has a ``wind:`` section,
with /crane/markers, /crane/track and /crane/track_markers once (transient-local),
/crane/plant_status;
subscribes /crane/cylinder_setpoint. The loop is ``crane_sim.sim.loop.ClosedLoop`` (the one
driver of every mode); this node is its DDS transport, one class per mode.

Modes (parameter ``mode``):
  lockstep: after publishing sample k, wait for the setpoint whose sample_stamp is sample k,
      then integrate the next period. Deterministic; as fast as the graph allows.
  realtime: paced by the wall clock (one period every ts). A late setpoint is applied when
      it arrives, a missing one holds the last target; after ``lock_after_missed`` periods in
      a row without a setpoint the cylinder locks (said on /crane/plant_status); leveling
      resumes when setpoints return. The loop runs as a realtime section
      (``crane_leveling.realtime``: garbage collector frozen, every thread SCHED_FIFO at
      ``realtime_priority`` where the OS grants it, else one warning; docs/graph.md).
The node exits (code 0) at the end of the track or the scenario's duration, with code 3 when a
physical failure (overturning, a wheelset off the tread, integrator failure:
``crane_sim.sim.verdict``) ended the run early, code 1 when setpoints stopped coming. With the
parameter ``report_file`` it writes its loop figures there as JSON
(``crane_sim.sim.loop.loop_report``).

With the parameter ``live`` (``[HOST:]PORT``) the node serves the run live to Foxglove
(``crane_sim.io.live``): every topic the recorder records (the contract's, in the node's
namespace), its own messages as it publishes them and the controller's and /rosout as they
arrive (raw subscriptions: the bytes the bag gets), each at the simulated time. ``live_wait``:
the first sample waits for a viewer's subscription. ``progress_file``: the simulated time is
kept there for ``crane-sim run``'s progress bar (``crane_sim.sim.loop.ProgressFile``).
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from typing import NamedTuple

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from crane_leveling.cdr import CdrError, read_cylinder_setpoint, read_leveling_status
from crane_leveling.executors import make_executor
from crane_leveling.realtime import FIFO_PRIORITY, RealtimeSection
from crane_sim.can.bus import BusError
from crane_sim.io import messages as m
from crane_sim.io import topics as tp
from crane_sim.io.live import LiveError, LiveServer, parse_endpoint
from crane_sim.io.scenario import load_scenario
from crane_sim.io.schema import ConfigError
from crane_sim.nodes.ros import message_class, qos_for
from crane_sim.sim.loop import (
    ClosedLoop,
    Command,
    PlantSample,
    ProgressFile,
    command_of,
    loop_report,
    percentiles_ms,
    start_messages,
    write_report,
)
from crane_sim.sim.verdict import EXIT_PHYSICAL_FAILURE

MODES = ("lockstep", "realtime")


class ReceivedSetpoint(NamedTuple):
    """A crane_msgs/CylinderSetpoint as received: stamps in ns, retraction m, rate m/s."""

    stamp_ns: int
    sample_ns: int
    retraction: float
    retraction_rate: float
    locked: bool


LINKS = ("dds", "can")
TICK_POLL_S = 0.001
"""s, realtime: poll instead of sleeping this long before each period's due time."""
SETPOINT_POLL_S = 0.005
"""s, realtime: poll (no sleep) this long after publishing a sample while its setpoint is
due, so that the answer is taken without an idle CPU's wake-up delay."""


class PlantNode(Node):
    def __init__(self):
        # Topics are relative names in the node's namespace (default /crane; -r __ns:=...).
        super().__init__("plant", namespace=tp.DEFAULT_NAMESPACE)
        self.declare_parameter(
            "scenario",
            "",
            ParameterDescriptor(description="path of the scenario YAML file (required)"),
        )
        self.declare_parameter(
            "mode",
            "lockstep",
            ParameterDescriptor(
                description="lockstep (wait for each setpoint) or realtime (wall-clock paced)"
            ),
        )
        self.declare_parameter(
            "lock_after_missed",
            5,
            ParameterDescriptor(
                description=(
                    "realtime: consecutive periods without a setpoint before the cylinder locks"
                ),
                integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)],
            ),
        )
        self.declare_parameter(
            "setpoint_timeout",
            10.0,
            ParameterDescriptor(
                description="lockstep: wall seconds to wait for a setpoint before giving up",
                floating_point_range=[
                    FloatingPointRange(from_value=0.1, to_value=3600.0, step=0.0)
                ],
            ),
        )
        self.declare_parameter(
            "wait_subscribers",
            1,
            ParameterDescriptor(
                description="start only when this many subscribers see the sensor topics "
                "(controller, recorder)",
                integer_range=[IntegerRange(from_value=0, to_value=100, step=1)],
            ),
        )
        self.declare_parameter(
            "startup_timeout",
            30.0,
            ParameterDescriptor(
                description="wall seconds to wait for the subscribers and the controller",
                floating_point_range=[
                    FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)
                ],
            ),
        )
        self.declare_parameter(
            "duration",
            0.0,
            ParameterDescriptor(
                description="simulated seconds to run (0: the scenario's duration / end of track)",
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e6, step=0.0)],
            ),
        )
        self.declare_parameter(
            "realtime_priority",
            FIFO_PRIORITY,
            ParameterDescriptor(
                description="realtime: SCHED_FIFO priority every thread of the node asks for "
                "(0: none); where the OS does not grant it, normal priority and one warning",
                integer_range=[IntegerRange(from_value=0, to_value=99, step=1)],
            ),
        )
        self.declare_parameter(
            "live",
            "",
            ParameterDescriptor(
                description="[HOST:]PORT: serve the run live to Foxglove over WebSocket (host "
                "default 127.0.0.1; empty: no live view)"
            ),
        )
        self.declare_parameter(
            "live_wait",
            False,
            ParameterDescriptor(
                description="with live: start the run once a viewer has subscribed to a topic"
            ),
        )
        self.declare_parameter(
            "progress_file",
            "",
            ParameterDescriptor(
                description="keep the simulated time in this file while running (for a "
                "progress bar; empty: none)"
            ),
        )
        self.declare_parameter(
            "report_file",
            "",
            ParameterDescriptor(
                description="write the loop figures (mode, simulated_s, wall_s, rtf, periods, "
                "latencies) to this JSON file at the end (empty: none)"
            ),
        )

        for name, default, what in (
            ("link", "dds", "how the controller is reached: dds (topics) or can (config/can/)"),
            ("can_interface", "remote", "link can: python-can interface (remote, socketcan)"),
            ("can_channel", "", "link can: channel (can0; ws://127.0.0.1:PORT/ for remote)"),
            ("can_config", "", "link can: the config/can directory (empty: the shipped one)"),
        ):
            self.declare_parameter(name, default, ParameterDescriptor(description=what))
        self.declare_parameter(
            "external_controller",
            False,
            ParameterDescriptor(
                description="link can: a real unit (wait startup_timeout for its heartbeat)"
            ),
        )

        path = self.get_parameter("scenario").value
        if not path:
            raise ConfigError("<parameters>", "scenario", "parameter is required (a scenario file)")
        self.mode = self.get_parameter("mode").value
        if self.mode not in MODES:
            raise ConfigError(
                "<parameters>", "mode", f"must be one of {', '.join(MODES)} (got {self.mode!r})"
            )
        self.report_file = self.get_parameter("report_file").value
        self.scenario = load_scenario(path)
        self.ts = self.scenario.ts

        self.pubs = {
            spec.name: self.create_publisher(
                message_class(spec.msgtype), spec.relative_name, qos_for(spec)
            )
            for spec in (
                tp.CLOCK,
                tp.INCLINOMETER,
                tp.LINKAGE_ANGLE,
                tp.STATE,
                tp.WIND,  # in every graph; sends only with the scenario's wind: section
                tp.TRACK,
                tp.PLANT_STATUS,
                tp.RUN_CONFIG,
                tp.MARKERS,
                tp.TRACK_MARKERS,
            )
        }
        self.setpoints: deque[ReceivedSetpoint] = deque(maxlen=100)
        # Raw, read by struct (crane_leveling.cdr): no rclpy message per setpoint and status
        # in the lockstep wait.
        self.create_subscription(
            message_class(tp.CYLINDER_SETPOINT.msgtype),
            tp.CYLINDER_SETPOINT.relative_name,
            self._on_setpoint,
            qos_for(tp.CYLINDER_SETPOINT, volatile=True),
            raw=True,
        )
        # Is the controller configured for this vehicle? Inferred from what it publishes.
        from crane_sim.sim.config_monitor import ConfigurationMonitor, expected_for

        self.config_monitor = ConfigurationMonitor(expected_for(self.scenario))
        self.create_subscription(
            message_class(tp.LEVELING_STATUS.msgtype),
            tp.LEVELING_STATUS.relative_name,
            self._on_controller_status,
            qos_for(tp.LEVELING_STATUS, volatile=True),
            raw=True,
        )
        self.executor_ = make_executor()  # the EventsExecutor where rclpy has it
        self.executor_.add_node(self)
        self.published = dict.fromkeys(self.pubs, 0)
        # sensor-to-setpoint latency: steady wall time (s) sample k went out / its setpoint came in
        self.published_at: dict[int, float] = {}
        self.setpoint_arrivals: dict[int, float] = {}
        self.link = self.get_parameter("link").value
        if self.link not in LINKS:
            raise ConfigError(
                "<parameters>", "link", f"must be one of {', '.join(LINKS)} (got {self.link!r})"
            )
        transport: LockstepTransport | RealtimeTransport | CanNodeTransport
        if self.link == "can":
            transport = CanNodeTransport(self)
        elif self.mode == "lockstep":
            transport = LockstepTransport(self, self.get_parameter("setpoint_timeout").value)
        else:
            transport = RealtimeTransport(self, self.get_parameter("lock_after_missed").value)
        self.transport = transport
        duration = self.get_parameter("duration").value
        self.loop = ClosedLoop(
            self.scenario, transport, end_time=duration if duration > 0 else None
        )
        self.plant = self.loop.plant
        self.report: dict | None = None  # the loop figures, once the loop has run
        self.start_time: float | None = None  # s, the plant's time when the loop started
        self.report_extra: dict = {}  # the mode's own report entries
        progress = self.get_parameter("progress_file").value
        self.progress = ProgressFile(progress) if progress else None
        self.live: LiveServer | None = None
        if endpoint := self.get_parameter("live").value:
            self._serve_live(endpoint)
        if self.progress is not None:
            self.loop.observe = lambda sample: self.progress.write(sample.state.time)

    def _serve_live(self, endpoint: str) -> None:
        """The live view: every recorded topic advertised; what the plant does not publish
        itself (the controller's topics, /rosout) forwarded from raw subscriptions."""
        host, port = parse_endpoint(endpoint, "live")
        namespace = self.get_namespace()
        self.live = LiveServer(host, port, f"crane-sim plant ({self.mode})", what="live")
        self.live.add_topics(tp.ALL_TOPICS, namespace)
        for spec in tp.ALL_TOPICS:
            if spec.name in self.pubs:
                continue
            self.create_subscription(
                message_class(spec.msgtype),
                spec.relative_name,
                functools.partial(self._forward, spec.resolve(namespace)),
                qos_for(spec, subscriber=True),
                raw=True,
            )
        self.get_logger().info(f"plant: live on {self.live.url}")

    def _now_ns(self) -> int:
        return m.Stamp.from_seconds(self.plant.time).nanoseconds

    def _forward(self, topic: str, raw: bytes) -> None:
        """A message the plant received, to the live view at the simulated time now (as the
        recorder stamps it)."""
        if self.live is not None:
            self.live.write(topic, self._now_ns(), raw)

    def _on_setpoint(self, raw: bytes) -> None:
        """A crane_msgs/CylinderSetpoint's CDR bytes."""
        try:
            setpoint = ReceivedSetpoint(*read_cylinder_setpoint(raw))
        except CdrError as exc:
            self._malformed(tp.CYLINDER_SETPOINT.relative_name, exc)
            return
        self.setpoints.append(setpoint)
        ns = setpoint.sample_ns
        self.setpoint_arrivals.setdefault(ns, time.monotonic())
        self._config_report(
            ns,
            self.config_monitor.on_setpoint(
                ns,
                setpoint.stamp_ns,
                setpoint.retraction,
                setpoint.retraction_rate,
                setpoint.locked,
            ),
        )

    def _on_controller_status(self, raw: bytes) -> None:
        """A crane_msgs/LevelingStatus's CDR bytes."""
        try:
            stamp_ns, _mode, _law, values, clipped = read_leveling_status(raw)
        except CdrError as exc:
            self._malformed(tp.LEVELING_STATUS.relative_name, exc)
            return
        _roll, _linkage, gamma, retraction, rate = values
        self._config_report(
            stamp_ns, self.config_monitor.on_status(gamma, retraction, rate, clipped)
        )

    def _malformed(self, topic: str, exc: CdrError) -> None:
        """A controller message that is not its type's CDR: dropped, said once a second."""
        self.get_logger().warning(
            f"plant: dropped a malformed message on {topic}: {exc}", throttle_duration_sec=1.0
        )

    def _config_report(self, sample_ns: int, line: str | None) -> None:
        """A new controller-configuration mismatch: one line on stderr and plant_status."""
        if line is None:
            return
        print(f"plant: {line}", file=sys.stderr, flush=True)
        self.publish([(tp.PLANT_STATUS, m.plant_status(m.Stamp(sample_ns), "FAULT", line))])

    def latencies(self) -> list[float]:
        """s, sensor publication to setpoint receipt, per sample that got a setpoint."""
        return sorted(
            self.setpoint_arrivals[ns] - t
            for ns, t in self.published_at.items()
            if ns in self.setpoint_arrivals
        )

    # -- publishing -------------------------------------------------------------------
    def publish(self, items) -> None:
        """Publish (topic, fields) items as the CDR bytes ``io.messages.encode`` gives: the
        bytes an offline bag stores, and a third of the CPU of filling rclpy messages (which
        rclpy then converts to C and serializes)."""
        live = self.live
        stamp = self._now_ns() if live is not None else 0
        with interrupts_held():  # a message out is a message counted (the report's counts)
            for spec, fields in items:
                raw = m.encode(spec.msgtype, fields)
                self.pubs[spec.name].publish(raw)
                self.published[spec.name] += 1
                if live is not None:
                    live.write(spec.resolve(self.get_namespace()), stamp, raw)

    def publish_sample(self, sample: PlantSample) -> None:
        """The controller's input first, stamped as sent (the latency's start); state and
        markers (the bigger part of the work) are built and published while the controller
        computes the setpoint."""
        self.publish(sample.sensor_messages())
        self.published_at.setdefault(sample.stamp.nanoseconds, time.monotonic())
        self.publish(sample.record_messages())

    # -- start-up ---------------------------------------------------------------------
    def wait_for_graph(self) -> None:
        if isinstance(self.transport, CanNodeTransport):
            self.transport.wait_for_graph()
            return
        need = self.get_parameter("wait_subscribers").value
        timeout = self.get_parameter("startup_timeout").value
        deadline = time.monotonic() + timeout
        sensor_pub = self.pubs[tp.INCLINOMETER.name]
        setpoints = self.resolve_topic_name(tp.CYLINDER_SETPOINT.relative_name)
        sensors = self.resolve_topic_name(tp.INCLINOMETER.relative_name)

        def missing() -> list[str]:
            """What the plant still waits for, named (empty: start). Realtime does not need
            the controller to start, but while subscribers are missing its absence is the
            likely reason: it is named too."""
            what = []
            short = (have := sensor_pub.get_subscription_count()) < need
            if (self.mode == "lockstep" or short) and self.count_publishers(setpoints) < 1:
                what.append(f"the controller (nobody publishes {setpoints} yet)")
            if short:
                what.append(f"{need - have} more subscriber(s) of {sensors} ({have} of {need})")
            return what

        if waiting := missing():
            # said at once: a plant started before its controller does not wait in silence
            print(
                f"plant: waiting up to {timeout:g} s for {'; '.join(waiting)}",
                file=sys.stderr,
                flush=True,
            )
        while waiting := missing():
            if time.monotonic() > deadline:
                named = "; ".join(
                    w.replace("the controller (nobody", "no controller (nobody") for w in waiting
                )
                raise TimeoutError(f"plant: startup_timeout: after {timeout:g} s: {named}")
            self.executor_.spin_once(timeout_sec=0.02)
        # Discovery is asynchronous: give the matched endpoints a moment to pair both ways.
        settle = time.monotonic() + 0.3
        while time.monotonic() < settle:
            self.executor_.spin_once(timeout_sec=0.02)

    # -- the loop -----------------------------------------------------------------------
    def run(self) -> None:
        self.publish(
            [
                *start_messages(m.Stamp.from_seconds(0.0), self.scenario.track),
                (tp.RUN_CONFIG, m.run_config(self.scenario, self.mode, self.loop.end_time)),
            ]
        )
        self.wait_for_graph()
        if self.live is not None and self.get_parameter("live_wait").value:
            self.get_logger().info(f"plant: waiting for a viewer on {self.live.url}")
            while not self.live.subscribed.is_set():
                self.executor_.spin_once(timeout_sec=0.05)
        self.get_logger().info(f"plant: {self.mode} run of {self.scenario.source} started")
        self.start_time = self.plant.time
        if self.mode == "realtime":
            # no collector pauses, SCHED_FIFO where granted (crane_leveling.realtime)
            with RealtimeSection(self.get_parameter("realtime_priority").value) as section:
                if section.warning is not None:
                    self.get_logger().warning(f"plant: {section.warning}")
                else:
                    self.get_logger().info(f"plant: {section.describe()}")
                self.report_extra = {"sched_fifo": section.fifo, "gc_disabled": True}
                self.loop.run()
        else:
            self.loop.run()
        self.make_report(interrupted=False)
        self.get_logger().info(f"plant: finished at t = {self.plant.time:.3f} s")

    def make_report(self, interrupted: bool) -> None:
        """The loop figures (:attr:`report`) of the periods run, to the end or to an interrupt
        (a run interrupted before its loop started has none)."""
        if self.start_time is None:
            return
        self.report = loop_report(
            self.mode,
            self.plant.time - self.start_time,
            self.loop.wall_s,
            self.loop.periods,
            **self.transport.figures(),
            **self.report_extra,
            interrupted=interrupted,
        )

    def take_setpoint(self, stamp: m.Stamp) -> ReceivedSetpoint | None:
        """The setpoint computed from sample ``stamp`` if it has arrived (older ones dropped)."""
        while self.setpoints:
            got = self.setpoints[0].sample_ns
            if got < stamp.nanoseconds:
                self.setpoints.popleft()
                continue
            if got == stamp.nanoseconds:
                return self.setpoints.popleft()
            return None
        return None


class LockstepTransport:
    """Lockstep over DDS: after publishing sample k, wait for the setpoint of the awaited
    sample (none awaited: hold the last target, as the offline loop does)."""

    def __init__(self, node: PlantNode, timeout: float):
        self.node = node
        self.timeout = timeout

    def publish(self, sample: PlantSample) -> None:
        self.node.publish_sample(sample)

    def command(self, sample: PlantSample) -> Command:
        stamp = sample.awaited
        if stamp is None:
            return command_of(None)
        deadline = time.monotonic() + self.timeout
        setpoint = self.node.take_setpoint(stamp)
        while setpoint is None:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"plant: no setpoint for sample {stamp.seconds:.3f} s "
                    f"within setpoint_timeout = {self.timeout} s (controller gone?)"
                )
            self.node.executor_.spin_once(timeout_sec=0.05)
            setpoint = self.node.take_setpoint(stamp)
        return command_of(setpoint)

    def figures(self) -> dict[str, float]:
        trips = percentiles_ms("round_trip", self.node.latencies())
        return {k: v for k, v in trips.items() if not k.endswith("_max_ms")}


class RealtimeTransport:
    """Realtime over DDS: one period every ts of wall time. The newest setpoint received in
    the period wins (a late one is applied when it arrives), none holds the last target;
    after ``lock_after`` periods in a row without one the cylinder locks, until setpoints
    return. Each period's supervision goes out on /crane/plant_status after the step."""

    def __init__(self, node: PlantNode, lock_after: int):
        self.node = node
        self.lock_after = lock_after
        self.next_tick: float | None = None
        self.missed_in_row = 0
        self.missed_total = 0
        self.late_total = 0
        self.locked = False
        self.last_target = None  # the last CylinderSetpoint received, or None: hold
        self.tick_lags: list[float] = []  # s each period started after its due time
        self._status: tuple[m.Stamp, str] | None = None  # to publish after the step

    def publish(self, sample: PlantSample) -> None:
        if self._status is not None:
            self._publish_status(*self._status)
            self._status = None
        self.node.publish_sample(sample)
        ts = self.node.ts
        if self.next_tick is None:
            self.next_tick = time.monotonic() + ts
            return
        self.next_tick += ts
        if self.next_tick < time.monotonic() - ts:  # far behind (debugger, overload): re-anchor
            self.next_tick = time.monotonic() + ts

    def _publish_status(self, stamp: m.Stamp, detail: str) -> None:
        node = self.node
        status = m.plant_status(
            stamp,
            "LOCKED" if self.locked else "ACTIVE",
            detail,
            retraction=node.plant.retraction,
            retraction_rate=node.plant.retraction_rate,
            samples_received=node.published[tp.INCLINOMETER.name],
            missed_samples=self.missed_total,
            stale_samples=self.late_total,
            fallback_count=self.missed_total,
        )
        node.publish([(tp.PLANT_STATUS, status)])

    def command(self, sample: PlantSample) -> Command:
        node, stamp = self.node, sample.stamp
        assert self.next_tick is not None
        # Receive until the period is over; the newest setpoint wins. The last
        # TICK_POLL_S before the tick only polls (no sleep), so that waking up from an
        # idle CPU (a VM's halted vCPU: up to milliseconds) does not delay the tick.
        while True:
            remaining = self.next_tick - time.monotonic()
            if remaining <= 0:
                break
            wait = min(remaining - TICK_POLL_S, 0.005)
            if (
                stamp.nanoseconds not in node.setpoint_arrivals
                and time.monotonic() - node.published_at.get(stamp.nanoseconds, 0.0)
                < SETPOINT_POLL_S
            ):
                wait = 0.0  # the answer is due: poll, do not let the CPU go idle
            node.executor_.spin_once(timeout_sec=wait if wait > 0 else 0.0)
        self.tick_lags.append(time.monotonic() - self.next_tick)
        fresh = None
        while node.setpoints:
            fresh = node.setpoints.popleft()
        detail = "setpoint received"
        if fresh is not None:
            got = m.Stamp(fresh.sample_ns)
            if got.nanoseconds != stamp.nanoseconds:
                self.late_total += 1
                detail = f"late setpoint (for sample {got.seconds:.3f} s) applied"
            self.missed_in_row = 0
            if self.locked:
                detail = "setpoints back: leveling resumed"
            self.locked = False
            self.last_target = fresh
        else:
            self.missed_in_row += 1
            self.missed_total += 1
            detail = f"no setpoint: holding ({self.missed_in_row} missed in a row)"
            if self.missed_in_row >= self.lock_after and not self.locked:
                self.locked = True
                node.get_logger().warning(
                    f"{self.missed_in_row} periods without a setpoint: cylinder locked"
                )
            if self.locked:
                detail = f"cylinder locked: {self.missed_in_row} periods without a setpoint"
        self._status = (stamp, detail)
        return Command(None, locked=True) if self.locked else command_of(self.last_target)

    def figures(self) -> dict[str, float]:
        return {
            **percentiles_ms("jitter", self.tick_lags),
            **percentiles_ms("latency", self.node.latencies()),
            "missed": self.missed_total,
            "late": self.late_total,
        }


class CanNodeTransport:
    """The CAN link (``link:=can``): the loop's CAN transport (crane_sim.can.transport) on the
    bus of ``can_interface``/``can_channel``, the DDS topics still published (state, markers,
    sensors, plant_status) and every CAN frame on ``can_frames``."""

    def __init__(self, node: PlantNode):
        from crane_leveling.can_contract import load_contract
        from crane_sim.can.bus import open_bus
        from crane_sim.can.plant_side import CanPlantSide, has_gyro
        from crane_sim.can.transport import CanTransport

        self.node = node
        config = node.get_parameter("can_config").value or None
        try:
            self.contract = load_contract(config)
        except ValueError as err:
            raise ConfigError("<parameters>", "can_config", str(err)) from None
        self.interface = node.get_parameter("can_interface").value
        channel = node.get_parameter("can_channel").value
        if not channel:
            raise ConfigError("<parameters>", "can_channel", "is required with link:=can")
        self.channel = channel
        self.bus = open_bus(self.interface, channel, self.contract.bitrate)
        self.side = CanPlantSide(self.bus, self.contract, node.ts, gyro=has_gyro(node.scenario))
        self.external = bool(node.get_parameter("external_controller").value)
        self.can = CanTransport(
            self.side,
            node.ts,
            node.mode,
            lock_after=node.get_parameter("lock_after_missed").value,
            setpoint_timeout=node.get_parameter("setpoint_timeout").value,
            say=lambda line: print(f"plant: {line}", file=sys.stderr, flush=True),
            status=self._status,
            answer=self._answer,
        )
        # the unit's frames decoded, as a DDS controller's setpoints: analysis, replay and
        # the configuration check see what the unit commanded
        self.setpoint_pub = node.create_publisher(
            message_class(tp.CYLINDER_SETPOINT.msgtype),
            tp.CYLINDER_SETPOINT.relative_name,
            qos_for(tp.CYLINDER_SETPOINT),
        )
        self.frames_pub = node.create_publisher(
            message_class(tp.CAN_FRAMES.msgtype),
            tp.CAN_FRAMES.relative_name,
            qos_for(tp.CAN_FRAMES),
        )
        node.published[tp.CAN_FRAMES.name] = 0
        self.stamp = m.Stamp.from_seconds(0.0)
        self.frame_id = "loopback" if self.interface == "remote" else channel
        self.closed = False

    def _status(self, stamp: m.Stamp, mode: str, detail: str) -> None:
        plant = self.node.plant
        self.node.publish(
            [
                (
                    tp.PLANT_STATUS,
                    m.plant_status(
                        stamp,
                        mode,
                        detail,
                        retraction=plant.retraction,
                        retraction_rate=plant.retraction_rate,
                        missed_samples=self.can.missed_total,
                        stale_samples=self.can.late_total,
                        fallback_count=self.can.locked_periods,
                    ),
                )
            ]
        )

    def _answer(self, sample: m.Stamp, frame) -> None:
        from types import SimpleNamespace

        setpoint = SimpleNamespace(
            stamp=sample.seconds + self.node.ts,
            sample_stamp=sample.seconds,
            retraction=frame.retraction,
            retraction_rate=frame.retraction_rate,
            locked=frame.locked,
        )
        self.setpoint_pub.publish(m.cylinder_setpoint_cdr(setpoint))

    def publish_frames(self) -> None:
        """The frames logged since the last call, on can_frames, stamped with the sample (as
        CDR bytes: filling an rclpy message per frame cost more than the frame's whole trip)."""
        with interrupts_held():
            for frame in self.side.take_frames():
                self.frames_pub.publish(m.can_frame_cdr(self.stamp, self.frame_id, frame))
                self.node.published[tp.CAN_FRAMES.name] += 1

    def wait_for_graph(self) -> None:
        """The recorder on the DDS side, then the unit's heartbeat, NMT start, operational."""
        from crane_leveling import can_contract as cc

        node = self.node
        need = node.get_parameter("wait_subscribers").value
        timeout = node.get_parameter("startup_timeout").value
        deadline = time.monotonic() + timeout
        sensor_pub = node.pubs[tp.INCLINOMETER.name]
        if (have := sensor_pub.get_subscription_count()) < need:
            # said at once, as the DDS plant says it: no wait in silence
            sensors = node.resolve_topic_name(tp.INCLINOMETER.relative_name)
            print(
                f"plant: waiting up to {timeout:g} s for {need - have} more subscriber(s) of "
                f"{sensors} ({have} of {need})",
                file=sys.stderr,
                flush=True,
            )
        while sensor_pub.get_subscription_count() < need:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"plant: startup_timeout: {sensor_pub.get_subscription_count()} of {need} "
                    f"sensor subscribers after {timeout} s"
                )
            node.executor_.spin_once(timeout_sec=0.02)
        settle = time.monotonic() + 0.3  # discovery: let the matched endpoints pair both ways
        while time.monotonic() < settle:
            node.executor_.spin_once(timeout_sec=0.02)
        node.get_logger().info(
            f"plant: waiting for the leveling unit's heartbeat (0x"
            f"{self.contract.controller_heartbeat:03X}) on {self.interface}:{self.channel}"
        )
        while self.side.last_heartbeat is None:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"plant: startup_timeout: no heartbeat of the leveling unit (node 0x"
                    f"{self.contract.controller_node_id:02X}) within {timeout} s"
                )
            time.sleep(0.01)
        self.side.nmt(cc.NMT_START)
        while self.side.unit_state != cc.NMT_OPERATIONAL:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"plant: startup_timeout: the leveling unit did not go operational "
                    f"after NMT start within {timeout} s"
                )
            time.sleep(0.005)
        self.publish_frames()

    def publish(self, sample: PlantSample) -> None:
        self.stamp = sample.stamp
        self.can.publish(sample)  # SYNC and the PDOs first: the latency starts there
        self.node.publish_sample(sample)
        self.publish_frames()

    def command(self, sample: PlantSample) -> Command:
        command = self.can.command(sample)
        self.publish_frames()
        return command

    def figures(self) -> dict:
        return {**self.can.figures(), "link": "can"}

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        # interrupted: no last answer to wait for (the controller was stopped with the
        # plant); the NMT stop still goes out on the bus, and its frames to the bag
        live = rclpy.ok()
        # (RCLError: the context went down under a publish, e.g. an external shutdown; the
        # rest is moot)
        if (
            live
            and not SIGNALLED
            and self.side.error is None
            and "silent" not in self.can.conditions
        ):
            with contextlib.suppress(RCLError):
                self.can.finish(1.0)  # s wall: a loaded host may delay the last answer
        self.side.close()  # NMT stop, then off the bus
        if live:
            with contextlib.suppress(RCLError):
                self.publish_frames()
        with contextlib.suppress(Exception):  # closed with the network already, or gone
            self.bus.shutdown()


def _log_ms(name: str, values: list[float]) -> str:
    """``name_p50_ms=.. name_p99_ms=.. name_max_ms=..`` of values in s."""
    return " ".join(f"{key}={value:.3f}" for key, value in percentiles_ms(name, values).items())


def _interrupted(node: PlantNode | None) -> int:
    """Exit code 130 for an interrupt, with the report of the periods run and one line,
    once the recorder has what was published."""
    if node is not None and rclpy.ok():
        _wait_for_acks(node)
    if node is not None and node.start_time is not None:
        node.make_report(interrupted=True)
        print(f"plant: interrupted at t = {node.plant.time:.3f} s", file=sys.stderr, flush=True)
    return 130


#: the signals that interrupted the plant (SIGINT, SIGTERM), in order; empty until one comes
SIGNALLED: list[int] = []
#: s the interrupted plant waits for its reliable subscribers (the recorder) to acknowledge
#: what it published; they ack from their middleware threads, in well under a period
ACK_WAIT_S = 1.0


#: [depth of interrupts_held sections, an interrupt came inside one]
_HELD = [0, False]


@contextlib.contextmanager
def interrupts_held() -> Iterator[None]:
    """A section the interrupt of :func:`_interrupt_on_signals` does not cut: it is raised
    when the section ends (a message published and not counted made the plant's report one
    short of the bag: two loaded fresh-clone runs, 2026-12-25)."""
    _HELD[0] += 1
    try:
        yield
    finally:
        _HELD[0] -= 1
    if _HELD[1] and not _HELD[0]:
        _HELD[1] = False
        raise KeyboardInterrupt


def _interrupt_on_signals(signum: int, _frame: object) -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the loop, as Ctrl-C does, while the
    context stays up (rclpy is initialised with ``SignalHandlerOptions.NO``): rclpy's own
    handler shut it down at once, and a reliable sample still on its way to the recorder
    was not sent again (one fresh-clone run in four, 2026-12-24). Inside
    :func:`interrupts_held` it is raised at the section's end. A second signal takes its
    default action and kills the plant at once."""
    SIGNALLED.append(signum)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    if _HELD[0]:
        _HELD[1] = True
        return
    raise KeyboardInterrupt


def _wait_for_acks(node: Node, timeout_s: float = ACK_WAIT_S) -> None:
    """Until every reliable subscriber has acknowledged every message published, or
    ``timeout_s`` (a subscriber gone without a goodbye)."""
    end = time.monotonic() + timeout_s
    for publisher in node.publishers:
        remaining = end - time.monotonic()
        if remaining <= 0:
            return
        with contextlib.suppress(RCLError):  # the context went down after all
            publisher.wait_for_all_acked(Duration(seconds=remaining))


def main(args=None) -> int:
    # Python's handlers for SIGINT and SIGTERM, not rclpy's: see _interrupt_on_signals
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt_on_signals)
    node = None
    code = 0
    try:
        node = PlantNode()
        node.run()
        if isinstance(node.transport, CanNodeTransport):
            node.transport.close()  # NMT stop: its frames go out before the final spin
        if node.loop.failure is not None:
            # the bag is complete up to here; the verdict went out on /crane/plant_status
            print(f"plant: {node.loop.failure.line()}", file=sys.stderr, flush=True)
            code = EXIT_PHYSICAL_FAILURE
        # Let reliable subscribers (the recorder) take the last samples before exiting.
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            node.executor_.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = _interrupted(node)
    except (RCLError, RuntimeError):
        # the interrupt's KeyboardInterrupt raised while pybind11 converted spin_once's
        # arguments, which it reports as a RuntimeError ("Unable to convert call
        # argument"); or an external shutdown under a publish: an interrupt either way,
        # not a node failure
        if rclpy.ok() and not SIGNALLED:
            raise
        code = _interrupted(node)
    except (ConfigError, LiveError) as err:
        print(f"plant: error: {err}", file=sys.stderr)
        code = 2
    except TimeoutError as err:
        print(f"{err}", file=sys.stderr)
        code = 1
    except BusError as err:
        print(f"plant: error: {err}", file=sys.stderr)
        code = 1
    finally:
        if node is not None and isinstance(node.transport, CanNodeTransport):
            node.transport.close()
        if node is not None:
            latency = _log_ms("latency", node.latencies())
            transport = node.transport
            if isinstance(transport, RealtimeTransport) and transport.tick_lags:
                print(
                    f"plant: realtime periods={len(transport.tick_lags)} "
                    f"{_log_ms('lag', transport.tick_lags)} "
                    f"missed={transport.missed_total} late={transport.late_total} {latency}",
                    file=sys.stderr,
                    flush=True,
                )
            if isinstance(transport, CanNodeTransport):
                latency = _log_ms("can_latency", transport.can.latencies)
            if node.report is not None:
                report = node.report
                print(
                    f"plant: loop mode={node.mode} simulated_s={report['simulated_s']:.3f} "
                    f"wall_s={report['wall_s']:.3f} rtf={report['rtf']:.2f} "
                    f"{latency}",
                    file=sys.stderr,
                    flush=True,
                )
                if node.report_file:
                    write_report(node.report_file, report)
            counts = ", ".join(f"{k}={v}" for k, v in sorted(node.published.items()))
            print(f"plant: published {counts}", file=sys.stderr, flush=True)
            if node.progress is not None:
                node.progress.write(node.plant.time, force=True)
                node.progress.close()
            if node.live is not None:
                node.live.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
