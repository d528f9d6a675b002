"""The lockstep graph and its floor (``crane_sim.tools.lockstep_floor``): the transport alone,
then with the in-process work per period measured here."""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

from crane_sim.tools.bench.graph import bench_graph
from crane_sim.tools.bench.scenarios import write_scenario
from crane_sim.tools.lockstep_floor import measure_floor


def measure_work(scenario_path: Path, warmup: int = 10) -> dict[str, Any]:
    """The in-process work of one lockstep period: the plant (``ClosedLoop`` over the
    scenario with a transport that only encodes every message of the sample and holds the
    command: sample, messages, model step), s of wall per period, median after ``warmup``
    periods (``messages_s``: the sample's messages alone, built and encoded); the leveling
    law (``crane_leveling.law``) on that run's sensor values, s per call, median after
    ``warmup`` calls."""
    import itertools

    from crane_leveling.law import SensorSample, make_law
    from crane_leveling.pairing import INCLINOMETER, LINKAGE
    from crane_sim.io import messages as m
    from crane_sim.io.scenario import load_scenario
    from crane_sim.sim.loop import HOLD, ClosedLoop, Command, PlantSample, leveling_params

    scenario = load_scenario(scenario_path)
    starts: list[float] = []
    encoding: list[float] = []
    sensors: list[SensorSample] = []

    class EncodeOnly:
        def publish(self, sample: PlantSample) -> None:
            start = time.perf_counter()
            starts.append(start)
            for spec, fields in sample.messages():
                m.encode(spec.msgtype, fields)
            encoding.append(time.perf_counter() - start)
            if not (sample.readings[INCLINOMETER] and sample.readings[LINKAGE]):
                return  # a dropped sensor message (faults): no sample for the law
            incl, link = sample.readings[INCLINOMETER][0], sample.readings[LINKAGE][0]
            sensors.append(
                SensorSample(sample.stamp.seconds, incl.roll, incl.pitch, link.linkage_angle)
            )

        def command(self, sample: PlantSample) -> Command:
            return HOLD

    ClosedLoop(scenario, EncodeOnly()).run()
    periods = [b - a for a, b in itertools.pairwise(starts)][warmup:]
    law = make_law(leveling_params(scenario))
    calls: list[float] = []
    for sample in sensors:
        start = time.perf_counter()
        law.update(sample, sample.stamp)
        calls.append(time.perf_counter() - start)
    return {
        "plant_s": statistics.median(periods),
        "plant_periods": len(periods),
        "messages_s": statistics.median(encoding[warmup:]),
        "law_s": statistics.median(calls[warmup:]),
        "law_calls": len(calls[warmup:]),
    }


def bench_lockstep_floor(scenario_path: Path, directory: Path, quick: bool) -> dict[str, Any]:
    """The lockstep floor (``tools.lockstep_floor``): the graph's per-period messages over
    DDS with no model and no law (``transport``), and with the in-process work of
    :func:`measure_work` as busy waits in the plant and the controller (``with_work``)."""
    work = measure_work(scenario_path)
    periods = 200 if quick else 1500
    return {
        "work": work,
        "transport": measure_floor(periods, 0.0, 0.0, directory / "floor0"),
        "with_work": measure_floor(periods, work["plant_s"], work["law_s"], directory / "floor1"),
    }


def bench_lockstep(quick: bool, directory: Path) -> dict[str, Any]:
    """The lockstep graph (paper scenario, 1 run quick, else 3), its floor, and the lockstep
    graph with the controller on the CAN bus (crane-sim's loopback bus, the reference
    can_controller; 1 run quick, else 3) with its floor: ``{"lockstep": [runs],
    "lockstep_floor": figures, "can_lockstep": [runs], "can_lockstep_floor": figures}``."""
    path = write_scenario(directory, "lockstep.yaml", duration=2.0 if quick else None)
    runs = 1 if quick else 3
    lockstep = [bench_graph(path, directory, "lockstep", f"lockstep{i}") for i in range(runs)]
    floor = bench_lockstep_floor(path, directory, quick)
    can = [
        bench_graph(path, directory, "lockstep", f"can_lockstep{i}", link="can")
        for i in range(runs)
    ]
    can_floor = bench_can_floor(floor["work"], directory, quick)
    return {
        "lockstep": lockstep,
        "lockstep_floor": floor,
        "can_lockstep": can,
        "can_lockstep_floor": can_floor,
    }


def bench_can_floor(work: dict[str, Any], directory: Path, quick: bool) -> dict[str, Any]:
    """The CAN lockstep's floor (``tools.lockstep_floor``, link "can"): the CAN graph's
    frames over the loopback bus and its messages to the recorder over DDS, with no model and
    no law (``transport``), and with the in-process work ``work`` of :func:`measure_work`
    (``with_work``)."""
    periods = 200 if quick else 1500
    return {
        "transport": measure_floor(periods, 0.0, 0.0, directory / "canfloor0", link="can"),
        "with_work": measure_floor(
            periods, work["plant_s"], work["law_s"], directory / "canfloor1", link="can"
        ),
    }
