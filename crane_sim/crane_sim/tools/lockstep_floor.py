"""The lockstep floor: how fast the lockstep graph's loop could run on this machine if the
transport (rclpy + Fast DDS) were the only cost besides a given compute per period.

Three processes stand for the graph's nodes (``python -m crane_sim.tools.lockstep_floor
ROLE ...``), on the real topics (``io.topics``, namespace /crane), QoS (``nodes.ros.qos_for``,
the controller's as ``crane_leveling.controller_node`` creates them) and executors:

* plant: per period publishes the CDR bytes of one paper-scenario sample (raw, stamps moved
  on by ts: clock, inclinometer, linkage angle, then state and markers, as the plant node
  orders them), waits for the setpoint whose sample_stamp is the sample, then busy-waits
  ``plant_work_s`` (the model step); subscribes the setpoint and the leveling status.
* controller: use_sim_time (so it subscribes /clock as the real one); on each linkage angle
  busy-waits ``controller_work_s`` (the law), then publishes a CylinderSetpoint echoing the
  stamp and a LevelingStatus (the sample's own answer, as bytes of the same size).
* recorder: use_sim_time; every topic raw with the recorder's QoS, spun as the recorder is
  (in bursts, every queued message taken), counting per topic.

:func:`measure_floor` runs the three on a leased ROS domain and returns ms per period, the
real-time factor and whether every setpoint matched and every message was recorded.

With ``link="can"`` (the CAN lockstep's floor) the controller is on the loopback CAN bus
(python-can-remote's server on 127.0.0.1, as ``crane-sim run --link can`` starts it):

* plant: per period publishes the same DDS messages for the recorder, then sends the CAN
  frames of a sample (SYNC with its counter, the inclinometer's and the encoder's TPDO1 at
  the contract's IDs and lengths), waits for the unit's setpoint frame with that counter,
  publishes the decoded setpoint and the four frames on /crane/can_frames (as the plant node
  logs every frame sent and received), then busy-waits ``plant_work_s``;
* unit (``can_unit``): a python-can client of the bus; on each encoder TPDO busy-waits
  ``controller_work_s``, then sends the setpoint frame (8 bytes, the SYNC counter last);
  until the first SYNC its heartbeat every 0.1 s says it is there;
* recorder: as above, on the CAN graph's topics.

The plant and the unit talk to the bus directly (python-can's ``recv``), not through
canopen's notifier thread and the contract's codecs as the nodes do: the floor is what the
transport costs, not our CAN stack.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import statistics
import struct
import subprocess
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

from crane_sim.io import topics as tp
from crane_sim.tools.repository import PAPER

#: what the plant publishes each period, in its order, and what the controller answers
PLANT_TOPICS = (tp.CLOCK, tp.INCLINOMETER, tp.LINKAGE_ANGLE, tp.STATE, tp.MARKERS)
CONTROLLER_TOPICS = (tp.CYLINDER_SETPOINT, tp.LEVELING_STATUS)
#: their stamp (header.stamp / clock) sits right after the 4-byte CDR encapsulation
STAMPED = (tp.CLOCK, tp.INCLINOMETER, tp.LINKAGE_ANGLE, tp.STATE)
#: what the CAN graph's plant publishes each period besides PLANT_TOPICS (the decoded
#: setpoint, every frame logged), and what its recorder takes
CAN_PLANT_TOPICS = (tp.CYLINDER_SETPOINT, tp.CAN_FRAMES)
#: frames per period on the bus, each one /crane/can_frames message: SYNC, two TPDOs, setpoint
CAN_FRAMES_PER_PERIOD = 4
#: bytes of the TPDOs the floor sends: the inclinometer's roll and pitch (2 x int32 at
#: 0.001 deg), the encoder's position (int32), as config/can/*.eds map them by default
TPDO_BYTES = (8, 4)
WARMUP_PERIODS = 20
"""periods run before the timed ones (published, answered and recorded, not timed)"""
SAMPLE_PERIOD = 25
"""the sample whose bytes are sent: the paper scenario's after this many periods (1 s)"""


def _busy(seconds: float) -> None:
    """Burn ``seconds`` (s) of CPU in a busy wait (stands for the model step or the law)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


#: which of PLANT_TOPICS carry the sample's stamp (decided once, not in the timed loop)
_SAMPLE_STAMPED = tuple(spec in STAMPED for spec in PLANT_TOPICS)


def _publish_sample(publishers: list[Any], raw: list[bytearray], stamp: int) -> None:
    """One period's PLANT_TOPICS messages (``raw``, in that order) out on ``publishers``, the
    stamped ones' header stamp (or clock) set to ``stamp`` (ns) in place."""
    for pub, buf, stamped in zip(publishers, raw, _SAMPLE_STAMPED):
        if stamped:
            struct.pack_into("<iI", buf, 4, *divmod(stamp, 1_000_000_000))
        pub.publish(bytes(buf))


def _loop_figures(walls: list[float], ts: float, matched: int, other: int) -> dict[str, Any]:
    """The plant role's figures of its timed periods (``walls``, s each; ``ts`` s)."""
    mean = statistics.fmean(walls)
    return {
        "ms_per_period_p50": 1e3 * statistics.median(walls),
        "ms_per_period_mean": 1e3 * mean,
        "rtf": ts / mean,
        "ts_s": ts,
        "setpoints_matched": matched,
        "setpoints_other": other,
    }


def write_sample(scenario_path: Path, out: Path) -> Path:
    """The CDR bytes of one closed-loop sample (``SAMPLE_PERIOD``) of the scenario and of the
    in-process controller's answer to it, with ts, as JSON (hex) at ``out``."""
    from crane_sim.io import messages as m
    from crane_sim.io.scenario import load_scenario
    from crane_sim.sim.loop import ClosedLoop, InProcessController, Message, leveling_params

    scenario = load_scenario(scenario_path)
    captured: dict[str, bytes] = {}

    class Capture(InProcessController):
        def write(self, items: list[Message], at: m.Stamp | None = None) -> None:
            captured.update((spec.name, m.encode(spec.msgtype, f)) for spec, f in items)

    controller = Capture(leveling_params(scenario))
    loop = ClosedLoop(scenario, controller)
    sample = loop.publish()
    for _ in range(SAMPLE_PERIOD):
        loop.step(controller.command(sample))
        sample = loop.publish()
    names = [s.name for s in (*PLANT_TOPICS, *CONTROLLER_TOPICS)]
    data = {"ts": scenario.ts, "stamp_ns": sample.stamp.nanoseconds}
    data["messages"] = {name: captured[name].hex() for name in names}
    out.write_text(json.dumps(data), encoding="utf-8")
    return out


def _node(name: str, sim_time: bool) -> Any:
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if sim_time else []
    return Node(name, namespace=tp.DEFAULT_NAMESPACE, parameter_overrides=overrides)


def _can_ids() -> tuple[int, int, int, int, int]:
    """The shipped contract's SYNC, inclinometer TPDO1, encoder TPDO1, setpoint and unit
    heartbeat IDs (config/can)."""
    from crane_leveling.can_contract import load_contract

    c = load_contract()
    return (
        c.sync_cob_id,
        c.inclinometer_tpdo,
        c.encoder_tpdo,
        c.setpoint_id,
        c.controller_heartbeat,
    )


def run_plant(
    sample_file: Path, periods: int, work_s: float, can_channel: str | None = None
) -> dict[str, Any]:
    """The plant role: ``WARMUP_PERIODS + periods`` lockstep periods; its figures (ms per
    timed period p50 / mean, setpoints matched / other). ``can_channel``: the controller is
    on that loopback CAN bus (``run_plant_can``)."""
    if can_channel is not None:
        return run_plant_can(sample_file, periods, work_s, can_channel)
    from crane_leveling.executors import make_executor
    from crane_leveling.stamps import ns_of
    from crane_sim.nodes.ros import message_class, qos_for

    sample = json.loads(sample_file.read_text(encoding="utf-8"))
    node = _node("plant", sim_time=False)
    pubs = [
        node.create_publisher(message_class(s.msgtype), s.relative_name, qos_for(s))
        for s in PLANT_TOPICS
    ]
    raw = [bytearray.fromhex(sample["messages"][s.name]) for s in PLANT_TOPICS]
    setpoints: deque[int] = deque()
    statuses = [0]
    sp, st = tp.CYLINDER_SETPOINT, tp.LEVELING_STATUS
    node.create_subscription(
        message_class(sp.msgtype),
        sp.relative_name,
        lambda msg: setpoints.append(ns_of(msg.sample_stamp)),
        qos_for(sp, volatile=True),
    )
    node.create_subscription(
        message_class(st.msgtype),
        st.relative_name,
        lambda _: statuses.__setitem__(0, statuses[0] + 1),
        qos_for(st, volatile=True),
    )
    executor = make_executor()
    executor.add_node(node)
    # every publisher sees its subscribers (controller and recorder; /clock: both through
    # use_sim_time), the controller's setpoint publisher is there; then discovery settles
    wanted = {tp.CLOCK.name: 2, tp.INCLINOMETER.name: 2, tp.LINKAGE_ANGLE.name: 2}
    deadline = time.monotonic() + 30.0
    while (
        any(p.get_subscription_count() < wanted.get(s.name, 1) for p, s in zip(pubs, PLANT_TOPICS))
        or node.count_publishers(sp.relative_name) < 1
    ):
        if time.monotonic() > deadline:
            raise TimeoutError("lockstep_floor plant: controller/recorder not seen in 30 s")
        executor.spin_once(timeout_sec=0.02)
    settle = time.monotonic() + 0.3
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.02)
    ts_ns = round(sample["ts"] * 1e9)
    matched = other = 0
    walls: list[float] = []
    for k in range(WARMUP_PERIODS + periods):
        start = time.perf_counter()
        stamp = sample["stamp_ns"] + k * ts_ns
        _publish_sample(pubs, raw, stamp)
        deadline = time.monotonic() + 10.0
        while True:
            while setpoints and setpoints[0] != stamp:
                setpoints.popleft()
                other += 1
            if setpoints:
                setpoints.popleft()
                matched += 1
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"lockstep_floor plant: no setpoint for period {k} in 10 s")
            executor.spin_once(timeout_sec=0.05)
        _busy(work_s)
        if k >= WARMUP_PERIODS:
            walls.append(time.perf_counter() - start)
    settle = time.monotonic() + 0.2  # the last status
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.02)
    sizes = {s.name: len(b) for s, b in zip(PLANT_TOPICS, raw)}
    sizes.update(
        (s.name, len(bytes.fromhex(sample["messages"][s.name]))) for s in CONTROLLER_TOPICS
    )
    return {
        **_loop_figures(walls, sample["ts"], matched, other),
        "statuses": statuses[0],
        "message_bytes": sizes,
    }


def run_plant_can(sample_file: Path, periods: int, work_s: float, channel: str) -> dict[str, Any]:
    """The plant role with the controller on the CAN bus at ``channel`` (module docstring)."""
    import can

    from crane_leveling.executors import make_executor
    from crane_sim.can.bus import open_bus
    from crane_sim.can.plant_side import Frame
    from crane_sim.io import messages as m
    from crane_sim.nodes.ros import message_class, qos_for

    sync_id, incl_id, enc_id, setpoint_id, heartbeat_id = _can_ids()
    sample = json.loads(sample_file.read_text(encoding="utf-8"))
    node = _node("plant", sim_time=False)
    specs = (*PLANT_TOPICS, *CAN_PLANT_TOPICS)
    pubs = {
        s.name: node.create_publisher(message_class(s.msgtype), s.relative_name, qos_for(s))
        for s in specs
    }
    raw = [bytearray.fromhex(sample["messages"][s.name]) for s in PLANT_TOPICS]
    setpoint_raw = bytearray.fromhex(sample["messages"][tp.CYLINDER_SETPOINT.name])
    executor = make_executor()
    executor.add_node(node)
    bus = open_bus("remote", channel)
    try:
        deadline = time.monotonic() + 30.0
        while any(p.get_subscription_count() < 1 for p in pubs.values()):
            if time.monotonic() > deadline:
                raise TimeoutError("lockstep_floor plant: recorder not seen in 30 s")
            executor.spin_once(timeout_sec=0.02)
        while (msg := bus.recv(timeout=0.1)) is None or msg.arbitration_id != heartbeat_id:
            if time.monotonic() > deadline:
                raise TimeoutError("lockstep_floor plant: no heartbeat of the CAN unit in 30 s")
        settle = time.monotonic() + 0.3
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.02)
            bus.recv(timeout=0.0)  # the heartbeats sent meanwhile
        ts_ns = round(sample["ts"] * 1e9)
        sample_pubs = [pubs[s.name] for s in PLANT_TOPICS]
        matched = other = 0
        walls: list[float] = []
        for k in range(WARMUP_PERIODS + periods):
            start = time.perf_counter()
            stamp = sample["stamp_ns"] + k * ts_ns
            _publish_sample(sample_pubs, raw, stamp)
            counter = k % 240 + 1
            frames = [
                (sync_id, bytes([counter])),
                (incl_id, bytes(TPDO_BYTES[0])),
                (enc_id, bytes(TPDO_BYTES[1])),
            ]
            for can_id, data in frames:
                bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
            deadline = time.monotonic() + 10.0
            while True:
                msg = bus.recv(timeout=0.05)
                if msg is not None and msg.arbitration_id == setpoint_id:
                    if msg.data[-1] == counter:
                        matched += 1
                        break
                    other += 1
                if time.monotonic() > deadline:
                    raise TimeoutError(f"lockstep_floor plant: no setpoint for period {k} in 10 s")
            frames.append((setpoint_id, bytes(msg.data)))
            struct.pack_into("<iI", setpoint_raw, 4, *divmod(stamp + ts_ns, 1_000_000_000))
            pubs[tp.CYLINDER_SETPOINT.name].publish(bytes(setpoint_raw))
            for i, (can_id, data) in enumerate(frames):  # as the plant node logs each frame
                frame = Frame(time.monotonic(), can_id, data, transmitted=i < 3)
                pubs[tp.CAN_FRAMES.name].publish(m.can_frame_cdr(m.Stamp(stamp), "loopback", frame))
            executor.spin_once(timeout_sec=0.0)
            _busy(work_s)
            if k >= WARMUP_PERIODS:
                walls.append(time.perf_counter() - start)
    finally:
        bus.shutdown()
    return {
        **_loop_figures(walls, sample["ts"], matched, other),
        "frames_per_period": CAN_FRAMES_PER_PERIOD,
    }


def run_can_unit(channel: str, work_s: float) -> None:
    """The CAN unit role, until SIGINT (module docstring)."""
    import threading

    import can

    from crane_sim.can.bus import open_bus
    from crane_sim.nodes.recorder import stop_on_signals

    sync_id, _incl, enc_id, setpoint_id, heartbeat_id = _can_ids()
    # SIGINT and SIGTERM only end the loop: a KeyboardInterrupt inside python-can-remote's
    # recv left its client unable to shut down (the bench's stop waited 10 s, then SIGTERM)
    stop = stop_on_signals()
    bus = open_bus("remote", channel)
    try:
        counter, synced, beat = 0, False, 0.0
        while not stop():
            msg = bus.recv(timeout=0.1)
            if not synced and time.monotonic() - beat >= 0.1:
                bus.send(can.Message(arbitration_id=heartbeat_id, data=b"\x05"))  # operational
                beat = time.monotonic()
            if msg is None:
                continue
            if msg.arbitration_id == sync_id:
                synced, counter = True, msg.data[0]
            elif msg.arbitration_id == enc_id:
                _busy(work_s)
                data = bytes(7) + bytes([counter])
                bus.send(can.Message(arbitration_id=setpoint_id, data=data, is_extended_id=False))
    finally:
        closing = threading.Thread(target=bus.shutdown, daemon=True)
        closing.start()
        closing.join(timeout=2.0)  # a client that cannot close does not hold the bench


def run_controller(sample_file: Path, work_s: float) -> None:
    """The controller role, until SIGINT: on each linkage angle ``work_s`` (s) of busy work,
    then the sample's setpoint (header.stamp = sample + ts, sample_stamp = the sample) and
    status (header.stamp = the sample), QoS and spin as ``crane_leveling.controller_node``."""
    from rclpy.clock import Clock
    from rclpy.clock_type import ClockType
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from crane_leveling.executors import spin
    from crane_leveling.qos import contract_qos
    from crane_msgs.msg import CylinderSetpoint, Inclinometer, LevelingStatus, LinkageAngle

    sample = json.loads(sample_file.read_text(encoding="utf-8"))
    node = _node("leveling_controller", sim_time=True)
    setpoint = deserialize_message(
        bytes.fromhex(sample["messages"][tp.CYLINDER_SETPOINT.name]), CylinderSetpoint
    )
    status = deserialize_message(
        bytes.fromhex(sample["messages"][tp.LEVELING_STATUS.name]), LevelingStatus
    )
    sp_pub = node.create_publisher(
        CylinderSetpoint, tp.CYLINDER_SETPOINT.relative_name, contract_qos(tp.CYLINDER_SETPOINT)
    )
    st_pub = node.create_publisher(
        LevelingStatus, tp.LEVELING_STATUS.relative_name, contract_qos(tp.LEVELING_STATUS)
    )
    config = node.create_publisher(
        String, tp.CONTROLLER_CONFIG.relative_name, contract_qos(tp.CONTROLLER_CONFIG)
    )
    config.publish(String(data="{}"))
    ts_ns = round(sample["ts"] * 1e9)

    def on_linkage(msg: Any) -> None:
        _busy(work_s)
        stamp = msg.header.stamp
        setpoint.sample_stamp = stamp
        setpoint.header.stamp.sec, setpoint.header.stamp.nanosec = divmod(
            stamp.sec * 1_000_000_000 + stamp.nanosec + ts_ns, 1_000_000_000
        )
        sp_pub.publish(setpoint)
        status.header.stamp = stamp
        st_pub.publish(status)

    incl, link = tp.INCLINOMETER, tp.LINKAGE_ANGLE
    node.create_subscription(Inclinometer, incl.relative_name, lambda _: None, contract_qos(incl))
    node.create_subscription(LinkageAngle, link.relative_name, on_linkage, contract_qos(link))
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    node.create_timer(0.01, lambda: None, clock=steady)  # the node's pairing-expiry timer
    spin(node)


def run_recorder(link: str = "dds") -> dict[str, int]:
    """The recorder role, until SIGINT: every topic the plant and the controller publish
    (``link`` "can": the CAN graph's plant's), raw, with the recorder's QoS, spun in bursts
    as ``nodes.recorder`` is; messages per topic (what was still queued at the end
    included)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.executors import ExternalShutdownException
    from rclpy.subscription import Subscription

    from crane_sim.nodes.recorder import spin_in_bursts, stop_on_signals
    from crane_sim.nodes.ros import message_class, qos_for

    node = _node("recorder", sim_time=True)
    topics = (*PLANT_TOPICS, *(CAN_PLANT_TOPICS if link == "can" else CONTROLLER_TOPICS))
    counts = {s.name: 0 for s in topics}
    subs: list[tuple[str, Subscription[Any]]] = []

    def drain() -> None:
        for name, sub in subs:
            with sub.handle:
                while sub.handle.take_message(sub.msg_type, True) is not None:
                    counts[name] += 1

    def on_message(name: str) -> None:
        counts[name] += 1
        drain()

    for spec in topics:
        sub = node.create_subscription(
            message_class(spec.msgtype),
            spec.relative_name,
            lambda _, n=spec.name: on_message(n),
            qos_for(spec, subscriber=True),
            raw=True,
            event_callbacks=SubscriptionEventCallbacks(
                matched=lambda _, n=spec.name: print(f"matched {n}", file=sys.stderr, flush=True)
            ),
        )
        subs.append((spec.name, sub))
    # as nodes.recorder: SIGINT ends the spin, the last drain runs before rclpy shuts down
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        spin_in_bursts(node, stop=stop_on_signals())
    drain()
    return counts


def measure_floor(
    periods: int,
    plant_work_s: float,
    controller_work_s: float,
    tmp: Path,
    scenario: Path | None = None,
    link: str = "dds",
) -> dict[str, Any]:
    """Plant, controller and recorder roles over DDS on a leased domain (discovery limited to
    localhost, as ``crane-sim run``; ``link`` "can": the controller on a loopback CAN bus
    started here, module docstring): ``periods`` timed lockstep periods after
    ``WARMUP_PERIODS``, ``plant_work_s`` / ``controller_work_s`` s of busy work per period.
    Returns ms per period p50 and mean, rtf (ts / mean period), the counts, ``all_matched``
    (every period got the setpoint of its sample, no other) and ``all_recorded`` (the
    recorder got every message of every period). ValueError (one line) for bad arguments;
    ``nodes.graph.GraphError`` naming the role that failed."""
    from crane_sim.nodes.graph import DomainLease, GraphError, node_env, stop

    if not isinstance(periods, int) or periods < 1:
        raise ValueError(f"lockstep floor: periods must be an integer >= 1 (got {periods!r})")
    if link not in ("dds", "can"):
        raise ValueError(f"lockstep floor: link must be dds or can (got {link!r})")
    for name, value in (("plant_work_s", plant_work_s), ("controller_work_s", controller_work_s)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 <= value <= 1):
            raise ValueError(f"lockstep floor: {name} must be in [0, 1] s (got {value!r})")
    tmp.mkdir(parents=True, exist_ok=True)
    sample_file = tmp / "lockstep_floor_sample.json"
    if not sample_file.is_file():
        write_sample(scenario or PAPER, sample_file)
    module = [sys.executable, "-m", "crane_sim.tools.lockstep_floor"]
    procs: dict[str, subprocess.Popen[bytes]] = {}
    with DomainLease() as lease:
        env = node_env(lease.domain)

        def start(role: str, *args: str) -> None:
            with (
                open(tmp / f"floor_{role}.out", "wb") as out,
                open(tmp / f"floor_{role}.log", "wb") as log,
            ):
                procs[role] = subprocess.Popen(
                    [*module, role, *args], env=env, stdout=out, stderr=log
                )

        def output(role: str) -> dict[str, Any]:
            code = procs[role].wait(timeout=600) if role == "plant" else stop(procs[role])
            lines = (tmp / f"floor_{role}.out").read_text(errors="replace").splitlines()
            if code not in (0, -2, 130) or (role not in ("controller", "can_unit") and not lines):
                tail = (tmp / f"floor_{role}.log").read_text(errors="replace").strip()[-600:]
                raise GraphError(f"lockstep floor: {role} exited with code {code}: {tail}")
            figures: dict[str, Any] = json.loads(lines[-1]) if lines else {}
            return figures

        try:
            if link == "can":
                from crane_sim.can.bus import free_port, loopback_channel, start_loopback_server

                port = free_port()
                procs["can_bus"] = start_loopback_server(port, tmp / "floor_can_bus.log")
                channel = loopback_channel(port)
                start("recorder", "--link", "can")
                start("can_unit", channel, repr(float(controller_work_s)))
                start(
                    "plant",
                    str(sample_file),
                    str(periods),
                    repr(float(plant_work_s)),
                    "--can-channel",
                    channel,
                )
                plant = output("plant")
                output("can_unit")
            else:
                start("recorder")
                start("controller", str(sample_file), repr(float(controller_work_s)))
                # the plant starts once the recorder is matched to the controller's publishers
                deadline = time.monotonic() + 60.0
                log = tmp / "floor_recorder.log"
                while not all(
                    f"matched {s.name}" in log.read_text(errors="replace")
                    for s in CONTROLLER_TOPICS
                ):
                    if time.monotonic() > deadline or any(
                        p.poll() is not None for p in procs.values()
                    ):
                        raise GraphError("lockstep floor: recorder and controller did not match")
                    time.sleep(0.05)
                start("plant", str(sample_file), str(periods), repr(float(plant_work_s)))
                plant = output("plant")
                output("controller")
            recorded: dict[str, int] = output("recorder")
        finally:
            for proc in procs.values():
                if proc.poll() is None:
                    stop(proc, timeout=3.0)
    total = WARMUP_PERIODS + periods
    expected = dict.fromkeys(recorded, total)
    if link == "can":
        expected[tp.CAN_FRAMES.name] = CAN_FRAMES_PER_PERIOD * total
        plant["can_port"] = port
    return {
        "periods": periods,
        "warmup_periods": WARMUP_PERIODS,
        "plant_work_us": 1e6 * plant_work_s,
        "controller_work_us": 1e6 * controller_work_s,
        "link": link,
        **plant,
        "all_matched": plant["setpoints_matched"] == total and plant["setpoints_other"] == 0,
        "recorded": recorded,
        "all_recorded": recorded == expected,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m crane_sim.tools.lockstep_floor", description=__doc__.split("\n")[0]
    )
    roles = parser.add_subparsers(dest="role", required=True)
    plant = roles.add_parser("plant", help="the plant role (started by measure)")
    plant.add_argument("sample", type=Path)
    plant.add_argument("periods", type=int)
    plant.add_argument("work_s", type=float)
    plant.add_argument("--can-channel", help="the controller on this loopback CAN bus")
    controller = roles.add_parser("controller", help="the controller role (started by measure)")
    controller.add_argument("sample", type=Path)
    controller.add_argument("work_s", type=float)
    unit = roles.add_parser("can_unit", help="the CAN unit role (started by measure)")
    unit.add_argument("channel")
    unit.add_argument("work_s", type=float)
    recorder = roles.add_parser("recorder", help="the recorder role (started by measure)")
    recorder.add_argument("--link", choices=("dds", "can"), default="dds")
    measure = roles.add_parser("measure", help="run the three roles; one JSON line")
    measure.add_argument("--link", choices=("dds", "can"), default="dds")
    measure.add_argument("--periods", type=int, default=1500, help="timed periods")
    measure.add_argument("--plant-work-us", type=float, default=0.0, help="us per period")
    measure.add_argument("--controller-work-us", type=float, default=0.0, help="us per period")
    args = parser.parse_args(argv)
    if args.role == "measure":
        import tempfile

        with tempfile.TemporaryDirectory(prefix="crane_floor_") as tmp:
            try:
                figures = measure_floor(
                    args.periods,
                    1e-6 * args.plant_work_us,
                    1e-6 * args.controller_work_us,
                    Path(tmp),
                    link=args.link,
                )
            except ValueError as exc:
                print(exc, file=sys.stderr)
                return 2
        print(json.dumps(figures))
        return 0
    if args.role == "can_unit":  # no ROS: a python-can client of the bus
        with contextlib.suppress(KeyboardInterrupt):
            run_can_unit(args.channel, args.work_s)
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    # the recorder role handles SIGINT itself (run_recorder), as nodes.recorder does
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO if args.role == "recorder" else None)
    try:
        if args.role == "plant":
            figures = run_plant(args.sample, args.periods, args.work_s, args.can_channel)
            print(json.dumps(figures), flush=True)
        elif args.role == "controller":
            run_controller(args.sample, args.work_s)
        else:
            print(json.dumps(run_recorder(args.link)), flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
