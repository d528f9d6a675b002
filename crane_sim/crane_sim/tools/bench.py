"""``python -m crane_sim.tools.bench`` (``make bench``): measured speed of the plant, the node graph
and the control loop. Prints one table and writes ``bench.json`` (repository root).

Sections (paper scenario unless said otherwise; leveling as in the scenario, i.e. on):

* offline: plant + leveling law in one process, no bag (``simulate_offline``). In-loop wall
  time of the sampling periods (start-up: trajectory precompute and model, reported
  separately), real-time factor, RHS evaluations, integrator steps; the same run with the
  paper's method (scipy ``solve_ivp`` RK45, rtol 1e-3, atol 1e-4, on the same model) and
  errors of both against a tight-tolerance reference run (built-in Dormand-Prince, rtol
  1e-10, atol 1e-12): max |d chassis roll| and max |d driving-wheel spring force|. These
  integrator comparisons run the paper scenario with the paper's pure-rolling kinematics
  (its precomputed trajectory); the shipped paper vehicle's creep contact is the "other
  contact model" rows. Median of ``--repeat`` runs (default 5).
* offline with bag: ``run_offline`` (what ``crane-sim run --mode offline`` does) in a child
  process: in-loop wall time, bag size and write rate, peak RSS of the process.
* lockstep graph: plant, controller and recorder over DDS; real-time factor of the loop and
  per-period round trip (sensor publication to setpoint receipt in the plant) p50/p99; beside
  it the lockstep floor (``tools.lockstep_floor``: the graph's messages over DDS with no
  model and no law, then with the in-process work per period measured here as busy waits:
  ms per period, the ceiling of the loop's rtf; ``--section lockstep`` runs this alone).
* realtime graph: 60 s scenario (the paper track's sequence repeated) paced by the wall
  clock, under a second process loading one core; period-start jitter (lag behind the due
  time) and sensor-to-setpoint latency p50/p99/max, missed periods; beside it the machine
  floor (an idle SCHED_FIFO-90 probe's wake-up lag; ``--section realtime`` runs this alone).
  Both graph runs: the plant's figures from ``<bag>/plant_report.json`` (written by
  ``crane-sim run``), wall time including start-up measured here.
* peak RSS (VmHWM) of every node process, polled from /proc while it runs.
* scaling: offline time against track length; ``crane-sim study`` of the shipped envelope
  study (config/studies/envelope.yaml, 80 variants) with 1 worker and with one worker per
  core, with its serial parts (cluster start and close) and the variants' phase alone
  (``--section study`` runs this section alone).

Each benchmark is a function returning its figures (a dict, the bench.json section). Those
that need a fresh process (start-up, cold code generation, offline with bag) run as
``python -m crane_sim.tools.bench_case NAME ...`` (one JSON line on stdout).

Timing targets live here, never in unit tests. ``--quick`` runs everything once on short
scenarios (what the test suite runs).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from crane_sim.model.kinematics import WheelsetTrajectory
    from crane_sim.model.parameters import Scenario


def _repository() -> Path:
    """The repository root: the working directory when it is one (``make bench``), else
    the one this (symlink-installed) module lives in."""
    for candidate in (Path.cwd(), Path(__file__).resolve().parents[3]):
        if (candidate / "config" / "scenarios" / "paper.yaml").is_file():
            return candidate
    return Path.cwd()


REPO = _repository()
PAPER = REPO / "config" / "scenarios" / "paper.yaml"
ENVELOPE_STUDY = REPO / "config" / "studies" / "envelope.yaml"

TARGETS = {
    "offline_rtf": 100.0,  # x real time, in-loop
    "offline_speedup_vs_paper": 5.0,  # x faster than scipy RK45 at equal or better accuracy
    "lockstep_rtf": 40.0,  # x real time, the loop (issue 17)
    "realtime_jitter_p99_ms": 1.0,  # with a second process loading one core
    "realtime_latency_p99_ms": 3.0,
    "study_speedup_2": 1.8,  # 2 local Dask workers over 1
    "realtime_missed": 0,
    "node_rss_mb": 250.0,
    "offline_rss_mb": 400.0,
}

NODE_MODULES = {
    "crane_sim.nodes.plant": "plant",
    "crane_leveling.controller_node": "controller",
    "crane_sim.nodes.recorder": "recorder",
}


# -- scenarios ---------------------------------------------------------------------------
def write_scenario(
    directory: Path, name: str, repeats: int = 1, duration: float | None = None, **changes: Any
) -> Path:
    """paper.yaml with its track sequence repeated ``repeats`` times (150 m each), the
    vehicle path made absolute; written to ``directory/name``."""
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"] = str((PAPER.parent / data["vehicle"]).resolve())
    data["track"]["segments"] = data["track"]["segments"] * repeats
    if duration is not None:
        data["duration"] = float(duration)
    data.update(changes)
    path = directory / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# -- peak RSS of child processes ------------------------------------------------------------
class ChildMemorySampler:
    """Polls /proc for this process's children and keeps the highest VmHWM (peak resident
    set, kB) seen per node (by module name in the command line). VmHWM only grows, so the
    last reading before a node exits is its peak up to then; the poll period is 50 ms."""

    def __init__(self, period: float = 0.05) -> None:
        self.period = period
        self.peak_kb: dict[str, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> ChildMemorySampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        me = str(os.getpid())
        while not self._stop.is_set():
            for entry in os.listdir("/proc"):
                if not entry.isdigit():
                    continue
                try:
                    status = Path(f"/proc/{entry}/status").read_text()
                    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
                    if fields.get("PPid", "").strip() != me or "VmHWM" not in fields:
                        continue
                    cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
                except (OSError, ValueError):
                    continue
                args = [a.decode(errors="replace") for a in cmdline]
                name = next((NODE_MODULES[a] for a in args if a in NODE_MODULES), None)
                if name is None:
                    continue
                kb = int(fields["VmHWM"].split()[0])
                self.peak_kb[name] = max(self.peak_kb.get(name, 0), kb)
            self._stop.wait(self.period)


# -- offline ---------------------------------------------------------------------------------
#: per-sample arrays of an offline run (simulate_offline(record=True)): name -> array
Series = dict[str, Any]


def _errors(series: Series, reference: Series) -> dict[str, float]:
    """Max |d chassis roll| (rad) and max |d driving-wheel spring force| (N) against a
    reference run, over the samples both have."""
    import numpy as np

    n = min(len(series["chassis_roll"]), len(reference["chassis_roll"]))
    return {
        "max_d_roll_rad": float(
            np.max(np.abs(series["chassis_roll"][:n] - reference["chassis_roll"][:n]))
        ),
        "max_d_spring_N": float(
            np.max(np.abs(series["spring_force"][:n] - reference["spring_force"][:n]))
        ),
    }


def bench_offline(
    scenario: Scenario,
    repeat: int,
    label: str,
    method: str,
    rtol: float,
    atol: float,
    trajectory: WheelsetTrajectory | None,
    reference: Series | None,
    leveling: bool | None = None,
) -> tuple[dict[str, Any], Series]:
    """``repeat`` in-process offline runs (simulate_offline, no bag) with the given solver:
    median in-loop wall time (s), real-time factor, RHS evaluations, steps; errors against
    ``reference`` if given. Returns the figures and the last run's series."""
    from crane_sim.cli.sweep import simulate_offline
    from crane_sim.model.parameters import SolverOptions

    scenario = replace(scenario, solver=SolverOptions(method=method, rtol=rtol, atol=atol))
    runs = []
    series: Series = {}
    for _ in range(repeat):
        result, series = simulate_offline(
            scenario, leveling=leveling, trajectory=trajectory, record=True
        )
        runs.append(result)
    loop = statistics.median(r.loop for r in runs)
    out = {
        "label": label,
        "method": method,
        "rtol": rtol,
        "atol": atol,
        "runs": len(runs),
        "simulated_s": runs[0].simulated,
        "loop_s": loop,
        "loop_s_all": [r.loop for r in runs],
        "rtf": runs[0].simulated / loop,
        "rhs_evaluations": runs[0].rhs_evaluations,
        "steps": runs[0].integrator_steps,
        "rejected_steps": runs[0].rejected_steps,
        "samples": runs[0].samples,
    }
    if reference is not None:
        out.update(_errors(series, reference))
    return out, series


def other_contact_model(scenario: Scenario) -> Scenario:
    """The scenario with the other contact model: for a pure-rolling vehicle the default
    vehicle's creep section (config/vehicles/ns1600a.yaml ``contact:``, or the
    ContactParameters defaults if that file is absent or not creep), pure rolling for a creep
    one."""
    from crane_sim.io.scenario import load_vehicle
    from crane_sim.model.contact import PURE_ROLLING, ContactParameters

    vehicle = scenario.vehicle
    if vehicle.contact.model != "pure_rolling":
        contact = PURE_ROLLING
    else:
        default = REPO / "config" / "vehicles" / "ns1600a.yaml"
        contact = load_vehicle(default).contact if default.is_file() else PURE_ROLLING
        if contact.model != "creep":
            contact = ContactParameters(model="creep")
    return replace(scenario, vehicle=replace(vehicle, contact=contact))


def run_case(name: str, *args: str, env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``python -m crane_sim.tools.bench_case NAME ARGS`` in a fresh process; its figures
    (the JSON line it prints last). RuntimeError with the tail of its stderr if it fails."""
    proc = subprocess.run(
        [sys.executable, "-m", "crane_sim.tools.bench_case", name, *args],
        capture_output=True,
        text=True,
        env=env,
    )
    if proc.returncode != 0:
        raise RuntimeError(
            f"bench case {name} failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}"
        )
    figures: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return figures


def bench_startup(scenario_path: Path) -> dict[str, Any]:
    """Start-up pieces in a fresh process (s): imports + scenario, model build, integrator
    (compiled step: generate C, load the cached library), trajectory precompute
    (:func:`crane_sim.tools.bench_case.startup`)."""
    return run_case("startup", str(scenario_path))


def bench_codegen_cold(scenario_path: Path) -> float:
    """s to generate and compile the step library with an empty cache (fresh process); nan
    without a C compiler (:func:`crane_sim.tools.bench_case.codegen`)."""
    with tempfile.TemporaryDirectory() as cache:
        figures = run_case(
            "codegen", str(scenario_path), env=dict(os.environ, XDG_CACHE_HOME=cache)
        )
    return float(figures["seconds"]) if figures["compiled"] else float("nan")


def bench_offline_bag(
    scenario_path: Path, directory: Path, duration: float | None
) -> dict[str, Any]:
    """run_offline in a fresh process (:func:`crane_sim.tools.bench_case.offline_bag`): loop
    wall time, bag size / write rate, peak RSS of the process."""
    bag = directory / "offline_bag"
    out = run_case("offline_bag", str(scenario_path), str(bag), str(duration or 0.0))
    size = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file())
    out.update(
        bag_bytes=size,
        write_rate_MB_s=size / out["loop_s"] / 1e6,
        write_rate_msg_s=out["messages"] / out["loop_s"],
        rtf=out["simulated_s"] / out["loop_s"],
    )
    return out


# -- graph -----------------------------------------------------------------------------------
#: plant_report.json keys of the realtime supervision (bench.json: ``realtime`` of that run)
REALTIME_KEYS = (
    "periods",
    "jitter_p50_ms",
    "jitter_p99_ms",
    "jitter_max_ms",
    "missed",
    "late",
    "latency_p50_ms",
    "latency_p99_ms",
    "latency_max_ms",
)
#: the file ``crane-sim run`` (run_graph) writes into the bag directory: the plant's loop
#: figures (mode, simulated_s, wall_s, rtf, ...; see nodes/plant.py)
PLANT_REPORT = "plant_report.json"


def bench_graph(
    scenario_path: Path,
    directory: Path,
    mode: str,
    name: str,
    duration: float = 0.0,
    leveling: bool = True,
) -> dict[str, Any]:
    """``crane-sim run --mode MODE`` (run_graph): total wall time, the plant's loop figures
    from ``<bag>/plant_report.json``, peak RSS of every node, bag size."""
    from crane_sim.nodes.graph import run_graph

    out = directory / name
    start = time.perf_counter()
    with ChildMemorySampler() as memory:
        run_graph(scenario_path, out, mode=mode, leveling=leveling, duration=duration)
    wall = time.perf_counter() - start
    report: dict[str, Any] = json.loads((out / PLANT_REPORT).read_text(encoding="utf-8"))
    stats: dict[str, Any] = {
        "mode": mode,
        "leveling": leveling,
        "total_wall_s": wall,
        **report,
        "peak_rss_mb": {k: v / 1024.0 for k, v in memory.peak_kb.items()},
    }
    if mode == "realtime":
        stats["realtime"] = {key: report[key] for key in REALTIME_KEYS}
    stats["bag_bytes"] = sum(
        f.stat().st_size for f in out.rglob("*") if f.is_file() and f.name != PLANT_REPORT
    )
    return stats


def measure_work(scenario_path: Path, warmup: int = 10) -> dict[str, Any]:
    """The in-process work of one lockstep period: the plant (``ClosedLoop`` over the
    scenario with a transport that only encodes every message of the sample and holds the
    command: sample, messages, model step), s of wall per period, median after ``warmup``
    periods; the leveling law (``crane_leveling.law``) on that run's sensor values, s per
    call, median after ``warmup`` calls."""
    import itertools

    from crane_leveling.law import SensorSample, make_law
    from crane_leveling.pairing import INCLINOMETER, LINKAGE
    from crane_sim.io import messages as m
    from crane_sim.io.scenario import load_scenario
    from crane_sim.sim.loop import HOLD, ClosedLoop, Command, PlantSample, leveling_params

    scenario = load_scenario(scenario_path)
    starts: list[float] = []
    sensors: list[SensorSample] = []

    class EncodeOnly:
        def publish(self, sample: PlantSample) -> None:
            starts.append(time.perf_counter())
            for spec, fields in sample.messages():
                m.encode(spec.msgtype, fields)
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
        "law_s": statistics.median(calls[warmup:]),
        "law_calls": len(calls[warmup:]),
    }


def bench_lockstep_floor(scenario_path: Path, directory: Path, quick: bool) -> dict[str, Any]:
    """The lockstep floor (``tools.lockstep_floor``): the graph's per-period messages over
    DDS with no model and no law (``transport``), and with the in-process work of
    :func:`measure_work` as busy waits in the plant and the controller (``with_work``)."""
    from crane_sim.tools.lockstep_floor import measure_floor

    work = measure_work(scenario_path)
    periods = 200 if quick else 1500
    return {
        "work": work,
        "transport": measure_floor(periods, 0.0, 0.0, directory / "floor0"),
        "with_work": measure_floor(periods, work["plant_s"], work["law_s"], directory / "floor1"),
    }


def bench_lockstep(quick: bool, directory: Path) -> dict[str, Any]:
    """The lockstep graph (paper scenario, 1 run quick, else 3) and its floor:
    ``{"lockstep": [runs], "lockstep_floor": figures}``."""
    path = write_scenario(directory, "lockstep.yaml", duration=2.0 if quick else None)
    runs = [
        bench_graph(path, directory, "lockstep", f"lockstep{i}") for i in range(1 if quick else 3)
    ]
    return {"lockstep": runs, "lockstep_floor": bench_lockstep_floor(path, directory, quick)}


# -- scaling ---------------------------------------------------------------------------------
def bench_track_length(directory: Path, repeats_list: list[int]) -> list[dict[str, float]]:
    """Offline (leveling off) start-up and loop time (s) of the paper track repeated
    ``repeats`` times, for each entry of ``repeats_list``."""
    from crane_sim.cli.sweep import simulate_offline
    from crane_sim.io.scenario import load_scenario

    rows: list[dict[str, float]] = []
    for repeats in repeats_list:
        path = write_scenario(directory, f"track_x{repeats}.yaml", repeats)
        scenario = load_scenario(path)
        result, _ = simulate_offline(scenario, leveling=False)
        rows.append(
            {
                "track_m": scenario.track.length,
                "simulated_s": result.simulated,
                "startup_s": result.startup,
                "loop_s": result.loop,
                "loop_per_simulated_s": result.loop / result.simulated,
                "startup_per_simulated_s": result.startup / result.simulated,
            }
        )
    return rows


def _cpu_loop(_: object = None) -> float:
    """s of a fixed pure-Python CPU loop."""
    start = time.perf_counter()
    total = 0
    for i in range(3_000_000):
        total += i * i
    return time.perf_counter() - start


def machine_parallel_speedup(cores: int) -> float:
    """Throughput of ``cores`` processes running a pure CPU loop at once over one process
    alone: what the machine offers right now (other load, shared cores) - the ceiling of
    the study's speed-up."""
    import multiprocessing

    ctx = multiprocessing.get_context(
        "fork" if "fork" in multiprocessing.get_all_start_methods() else None
    )
    alone = min(_cpu_loop() for _ in range(2))
    with ctx.Pool(cores) as pool:
        start = time.perf_counter()
        pool.map(_cpu_loop, range(cores), chunksize=1)
        together = time.perf_counter() - start
    return cores * alone / together


def bench_study(quick: bool, directory: Path) -> dict[str, Any]:
    """``crane-sim study`` on an embedded cluster of 1 and of 2 workers (wall s, speed-up):
    the shipped envelope study (config/studies/envelope.yaml, 80 variants; ``quick``: 2
    speed variants of a 1 s run); the per-variant overhead (study wall with 1 worker per
    variant minus the variant run in this process, warm) and the machine's own parallel
    speed-up now (the ceiling); then the serial parts (cluster start, close) and the
    variants' phase alone (submit to last result): its speed-up and overhead per variant.

    The shipped study, not a toy one: with 6 variants the cluster's serial start and close
    (about 1 s) capped the speed-up near 1.5x whatever the variants cost."""
    import shutil

    from crane_sim.study.engine import run_study
    from crane_sim.study.spec import load_study
    from crane_sim.study.variant import run_variant

    if quick:
        path = write_scenario(directory, "study_scenario.yaml", duration=1.0)
        study_file = directory / "study.yaml"
        study_file.write_text(
            yaml.safe_dump({"scenario": path.name, "vary": {"speed_kmh": [30.0, 35.0]}}),
            encoding="utf-8",
        )
    else:
        study_file = ENVELOPE_STUDY
    study = load_study(study_file)
    n = len(study.variants)
    cores = os.cpu_count() or 1
    machine = machine_parallel_speedup(min(2, cores))
    runs = {}
    for workers in (1, 2):
        out = directory / f"study{workers}"
        shutil.rmtree(out, ignore_errors=True)
        runs[workers] = run_study(study, out, workers=workers)
    walls = {workers: run.wall_s for workers, run in runs.items()}
    variant = study.variants[0]
    run_variant(variant.scenario, str(variant.scenario_path))  # warm (code generation)
    start = time.perf_counter()
    for v in study.variants:
        run_variant(v.scenario, str(v.scenario_path))
    in_process = (time.perf_counter() - start) / n
    one, two = runs[1], runs[2]
    return {
        "variants": n,
        "cores": cores,
        "machine_parallel_speedup": machine,
        "one_worker_s": walls[1],
        "two_workers_s": walls[2],
        "speedup": walls[1] / walls[2],
        "variant_in_process_s": in_process,
        "overhead_per_variant_s": walls[1] / n - in_process,
        # the serial parts (cluster start, close) and the variants' phase alone: its speed-up
        # and its overhead per variant over the variant run in this process
        "cluster_start_s": [one.startup_s, two.startup_s],
        "cluster_close_s": [one.close_s, two.close_s],
        "tasks_one_worker_s": one.tasks_s,
        "tasks_two_workers_s": two.tasks_s,
        "tasks_speedup": one.tasks_s / two.tasks_s if two.tasks_s > 0 else float("nan"),
        "task_overhead_per_variant_s": one.tasks_s / n - in_process,
    }


class CoreLoad:
    """A second process keeping one core busy (a pure-Python loop) while the block runs:
    the realtime bench's load."""

    def __enter__(self) -> CoreLoad:
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.kill()
        self.proc.wait()


#: the machine-floor probe: a thread at SCHED_FIFO 90 (where granted) with nothing to do but
#: wake up every PERIOD s; on SIGTERM one JSON line of its wake-up lags
_FLOOR_PROBE = """
import gc, json, os, signal, sys, time
gc.disable()
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(90))
    fifo = True
except (OSError, AttributeError):
    fifo = False
period, lags, running = float(sys.argv[1]), [], [True]
signal.signal(signal.SIGTERM, lambda *_: running.__setitem__(0, False))
due = time.monotonic()
while running[0]:
    due += period
    time.sleep(max(0.0, due - time.monotonic()))
    lags.append(time.monotonic() - due)
lags.sort()
n = len(lags)
print(json.dumps({"sched_fifo": fifo, "wakeups": n, "lag_p50_ms": 1e3 * lags[n // 2],
    "lag_p99_ms": 1e3 * lags[min(n - 1, int(0.99 * n))], "lag_max_ms": 1e3 * lags[-1],
    "late_1ms_pct": 100.0 * sum(x > 1e-3 for x in lags) / n}))
"""


class MachineFloor:
    """What the machine itself grants a realtime thread while the block runs: a probe process
    at SCHED_FIFO 90 (above the nodes' 10) that only wakes up every ``period`` s. Its wake-up
    lag is the floor under the plant's period jitter: on a VM whose vCPUs the hypervisor
    preempts (not always reported as steal time) no priority in the guest goes below it.
    ``figures``: lag p50 / p99 / max (ms), share of wake-ups more than 1 ms late (%)."""

    def __init__(self, period: float) -> None:
        self.period = period
        self.figures: dict[str, Any] = {}

    def __enter__(self) -> MachineFloor:
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _FLOOR_PROBE, str(self.period)],
            stdout=subprocess.PIPE,
            text=True,
        )
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.terminate()
        out, _ = self.proc.communicate(timeout=30)
        lines = out.strip().splitlines()
        self.figures = json.loads(lines[-1]) if lines else {}


def bench_realtime(directory: Path, quick: bool) -> dict[str, Any]:
    """The realtime graph under a second process loading one core, with the machine floor
    measured alongside (``machine_floor``)."""
    from crane_sim.io.scenario import load_scenario

    duration = 3.0 if quick else 60.0
    path = write_scenario(directory, "realtime.yaml", repeats=1 if quick else 5)
    # leveling off: with the law on, the closed loop diverges on tracks longer than the
    # paper's (growing roll oscillation after ~20 s, see the notes); the controller
    # still answers every sample (locked setpoints)
    with CoreLoad(), MachineFloor(load_scenario(path).ts) as floor:
        # HIL under load: a second process keeps one core busy
        result = bench_graph(
            path, directory, "realtime", "realtime", duration=duration, leveling=False
        )
    result["core_load"] = True
    result["machine_floor"] = floor.figures
    return result


# -- table -----------------------------------------------------------------------------------
def _fmt(value: float | None, spec: str = ".3g") -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and value != value:
        return "nan"
    return format(value, spec)


def _met(ok: bool | None) -> str:
    return "-" if ok is None else ("yes" if ok else "NO")


def table(results: dict[str, Any]) -> str:
    """The benchmark table (section, metric, value, target, met) of ``run``'s results."""
    rows: list[tuple[str, str, str, str, bool | None]] = []  # section, metric, value, target, met
    off = results.get("offline", {})
    ours, paper, off_lev = off.get("built_in"), off.get("paper_method"), off.get("leveling_off")
    if ours:
        rows.append(
            (
                "offline paper, pure rolling",
                f"in-loop wall (median of {ours['runs']})",
                f"{ours['loop_s']:.3f} s",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "real-time factor",
                f"{ours['rtf']:.0f}x",
                "100x",
                ours["rtf"] >= TARGETS["offline_rtf"],
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "RHS evaluations / steps (rejected)",
                f"{ours['rhs_evaluations']} / {ours['steps']} ({ours['rejected_steps']})",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "error vs reference: roll / spring force",
                f"{_fmt(ours.get('max_d_roll_rad'))} rad / {_fmt(ours.get('max_d_spring_N'))} N",
                "<= paper method",
                None
                if not paper
                else ours["max_d_roll_rad"] <= paper["max_d_roll_rad"]
                and ours["max_d_spring_N"] <= paper["max_d_spring_N"],
            )
        )
    if paper:
        rows.append(
            (
                "paper method",
                f"scipy RK45 1e-3/1e-4: wall (median of {paper['runs']})",
                f"{paper['loop_s']:.3f} s ({paper['rtf']:.1f}x)",
                "",
                None,
            )
        )
        rows.append(
            (
                "paper method",
                "RHS evaluations / steps (rejected)",
                f"{paper['rhs_evaluations']} / {paper['steps']} ({paper['rejected_steps']})",
                "",
                None,
            )
        )
        rows.append(
            (
                "paper method",
                "error vs reference: roll / spring force",
                f"{_fmt(paper.get('max_d_roll_rad'))} rad / {_fmt(paper.get('max_d_spring_N'))} N",
                "",
                None,
            )
        )
        if ours:
            speedup = paper["loop_s"] / ours["loop_s"]
            rows.append(
                (
                    "offline paper, pure rolling",
                    "speed-up over the paper method",
                    f"{speedup:.1f}x",
                    "5x",
                    speedup >= TARGETS["offline_speedup_vs_paper"],
                )
            )
    ref = off.get("reference")
    if ref:
        rows.append(
            (
                "reference",
                f"built-in rtol {ref['rtol']:g} atol {ref['atol']:g}",
                f"{ref['loop_s']:.3f} s, {ref['rhs_evaluations']} RHS",
                "",
                None,
            )
        )
    if off.get("reference_check"):
        chk = off["reference_check"]
        rows.append(
            (
                "reference",
                "vs scipy DOP853 rtol 1e-10: roll / spring",
                f"{_fmt(chk['max_d_roll_rad'])} rad / {_fmt(chk['max_d_spring_N'])} N",
                "",
                None,
            )
        )
    for key, what in (
        ("other_contact", "leveling on"),
        ("other_contact_leveling_off", "leveling off"),
    ):
        other = off.get(key)
        if other:
            rows.append(
                (
                    f"offline {other['label']} contact",
                    f"{what}: in-loop wall / rtf",
                    f"{other['loop_s']:.3f} s / {other['rtf']:.0f}x",
                    "100x" if what == "leveling on" else "",
                    other["rtf"] >= TARGETS["offline_rtf"] if what == "leveling on" else None,
                )
            )
    if off_lev:
        rows.append(
            (
                "offline paper, pure rolling, leveling off",
                "in-loop wall / real-time factor",
                f"{off_lev['loop_s']:.3f} s / {off_lev['rtf']:.0f}x",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling, leveling off",
                "RHS evaluations / steps (rejected)",
                f"{off_lev['rhs_evaluations']} / {off_lev['steps']} ({off_lev['rejected_steps']})",
                "",
                None,
            )
        )
    st = results.get("startup")
    if st:
        rows.append(
            (
                "start-up",
                "imports+scenario / model / integrator load / trajectory",
                f"{st['imports_and_scenario_s']:.2f} / {st['model_build_s']:.2f} / "
                f"{st['integrator_load_s']:.2f} / {st['trajectory_s']:.2f} s",
                "",
                None,
            )
        )
    if results.get("codegen_cold_s") is not None:
        rows.append(
            (
                "start-up",
                "generate + compile step library (cold cache, once)",
                f"{_fmt(results['codegen_cold_s'], '.1f')} s",
                "",
                None,
            )
        )
    bag = results.get("offline_bag")
    if bag:
        rows.append(
            (
                "offline with bag",
                "in-loop wall / real-time factor",
                f"{bag['loop_s']:.3f} s / {bag['rtf']:.0f}x",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline with bag",
                "bag size / write rate",
                f"{bag['bag_bytes'] / 1e6:.2f} MB / {bag['write_rate_MB_s']:.1f} MB/s, "
                f"{bag['write_rate_msg_s']:.0f} msg/s",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline with bag",
                "peak RSS of the process",
                f"{bag['peak_rss_mb']:.0f} MB",
                "400 MB",
                bag["peak_rss_mb"] <= TARGETS["offline_rss_mb"],
            )
        )
    lock = results.get("lockstep")
    if lock:
        rtf = statistics.median(r["rtf"] for r in lock)
        rows.append(
            (
                "lockstep graph",
                f"loop real-time factor (median of {len(lock)})",
                f"{rtf:.1f}x",
                f"{TARGETS['lockstep_rtf']:.0f}x",
                rtf >= TARGETS["lockstep_rtf"],
            )
        )
        p50 = statistics.median(r["round_trip_p50_ms"] for r in lock)
        p99 = statistics.median(r["round_trip_p99_ms"] for r in lock)
        rows.append(
            (
                "lockstep graph",
                "round trip per period p50 / p99",
                f"{p50:.2f} / {p99:.2f} ms",
                "",
                None,
            )
        )
        rows.append(
            (
                "lockstep graph",
                "wall incl. start-up / bag size",
                f"{lock[0]['total_wall_s']:.1f} s / {lock[0]['bag_bytes'] / 1e6:.2f} MB",
                "",
                None,
            )
        )
    floor = results.get("lockstep_floor")
    if floor:
        work, bare, loaded = floor["work"], floor["transport"], floor["with_work"]
        for what, f in (
            ("floor: transport alone (rclpy + Fast DDS)", bare),
            (
                f"floor: + in-process work (plant {1e6 * work['plant_s']:.0f} us, "
                f"law {1e6 * work['law_s']:.0f} us per period)",
                loaded,
            ),
        ):
            ok = "" if f["all_matched"] and f["all_recorded"] else ", NOT ALL MATCHED/RECORDED"
            rows.append(
                (
                    "lockstep graph",
                    f"{what}: ms/period p50 / mean",
                    f"{f['ms_per_period_p50']:.2f} / {f['ms_per_period_mean']:.2f} ms "
                    f"({f['rtf']:.0f}x, {f['periods']} periods{ok})",
                    "",
                    None,
                )
            )
    rt = results.get("realtime")
    if rt:
        r = rt["realtime"]
        rows.append(
            (
                "realtime graph",
                f"{rt['simulated_s']:.0f} s run (leveling "
                f"{'on' if rt['leveling'] else 'off'}): periods / missed / late",
                f"{r['periods']:.0f} / {r['missed']:.0f} / {r['late']:.0f}",
                "0 missed",
                r["missed"] <= TARGETS["realtime_missed"],
            )
        )
        rows.append(
            (
                "realtime graph",
                "period jitter p50 / p99 / max",
                f"{r['jitter_p50_ms']:.2f} / {r['jitter_p99_ms']:.2f}"
                f" / {r['jitter_max_ms']:.2f} ms",
                f"p99 {TARGETS['realtime_jitter_p99_ms']:g} ms",
                r["jitter_p99_ms"] <= TARGETS["realtime_jitter_p99_ms"],
            )
        )
        floor = rt.get("machine_floor")
        if floor:
            rows.append(
                (
                    "realtime graph",
                    "machine floor: idle FIFO-90 thread's wake-up lag p50 / p99 / max",
                    f"{floor['lag_p50_ms']:.2f} / {floor['lag_p99_ms']:.2f}"
                    f" / {floor['lag_max_ms']:.2f} ms ({floor['late_1ms_pct']:.1f} % > 1 ms)",
                    "",
                    None,
                )
            )
        rows.append(
            (
                "realtime graph",
                "sensor-to-setpoint latency p50 / p99 / max",
                f"{r['latency_p50_ms']:.2f} / {r['latency_p99_ms']:.2f} / "
                f"{r['latency_max_ms']:.2f} ms",
                f"p99 {TARGETS['realtime_latency_p99_ms']:g} ms",
                r["latency_p99_ms"] <= TARGETS["realtime_latency_p99_ms"],
            )
        )
    graphs = (lock or []) + ([rt] if rt else [])
    if graphs:
        peaks: dict[str, float] = {}
        for g in graphs:
            for k, v in g["peak_rss_mb"].items():
                peaks[k] = max(peaks.get(k, 0.0), v)
        for k in sorted(peaks):
            rows.append(
                ("peak RSS", k, f"{peaks[k]:.0f} MB", "250 MB", peaks[k] <= TARGETS["node_rss_mb"])
            )
    for row in results.get("track_length", []):
        rows.append(
            (
                "scaling: track",
                f"{row['track_m']:.0f} m ({row['simulated_s']:.1f} s), leveling off",
                f"loop {row['loop_s']:.3f} s ({1e3 * row['loop_per_simulated_s']:.1f} ms/s), "
                f"start-up {row['startup_s']:.2f} s",
                "",
                None,
            )
        )
    sw = results.get("study")
    if sw:
        rows.append(
            (
                "scaling: study",
                f"{sw['variants']} variants, 1 / 2 local Dask workers",
                f"{sw['one_worker_s']:.2f} / {sw['two_workers_s']:.2f} s, speed-up "
                f"{sw['speedup']:.2f}x",
                f">= {TARGETS['study_speedup_2']:g}x",
                sw["speedup"] >= TARGETS["study_speedup_2"],
            )
        )
        rows.append(
            (
                "scaling: study",
                "overhead per variant (1 worker vs in-process)",
                f"{sw['overhead_per_variant_s']:.2f} s (variant "
                f"{sw['variant_in_process_s']:.2f} s in-process)",
                "",
                None,
            )
        )
        if "tasks_speedup" in sw:
            start1, start2 = sw["cluster_start_s"]
            close1, close2 = sw["cluster_close_s"]
            rows.append(
                (
                    "scaling: study",
                    "serial parts: cluster start / close (1 / 2 workers)",
                    f"{start1:.2f} / {start2:.2f} s, {close1:.2f} / {close2:.2f} s",
                    "",
                    None,
                )
            )
            rows.append(
                (
                    "scaling: study",
                    "variants' phase alone: 1 / 2 workers, overhead per variant",
                    f"{sw['tasks_one_worker_s']:.2f} / {sw['tasks_two_workers_s']:.2f} s, "
                    f"{sw['tasks_speedup']:.2f}x, {sw['task_overhead_per_variant_s']:.2f} s",
                    "",
                    None,
                )
            )
        rows.append(
            (
                "scaling: study",
                "machine now: 2 CPU loops at once vs 1",
                f"{sw['machine_parallel_speedup']:.2f}x (the ceiling of the speed-up)",
                "",
                None,
            )
        )
    header = ("section", "metric", "value", "target", "met")
    widths = [max(len(str(r[i])) for r in [*rows, header]) for i in range(4)]
    lines = [
        "  ".join(str(h).ljust(w) for h, w in zip(header[:4], widths)) + "  met",
        "  ".join("-" * w for w in widths) + "  ---",
    ]
    for r in rows:
        lines.append("  ".join(str(v).ljust(w) for v, w in zip(r[:4], widths)) + "  " + _met(r[4]))
    return "\n".join(lines)


# -- main ------------------------------------------------------------------------------------
def run(
    quick: bool, repeat: int, out_json: Path | None, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """Every benchmark; the results (bench.json content, with the table), written to
    ``out_json`` if given."""
    from crane_sim.cli.sweep import simulate_offline
    from crane_sim.io.scenario import load_scenario
    from crane_sim.model.parameters import SolverOptions

    results: dict[str, Any] = {
        "machine": {
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "load_average_start": os.getloadavg(),
        },
        "quick": quick,
    }
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crane_bench_") as tmp_name:
        tmp = Path(tmp_name)
        duration = 2.0 if quick else None
        paper_path = write_scenario(tmp, "paper.yaml", duration=duration)
        shipped = load_scenario(paper_path)
        # the integrator comparisons (reference, paper method, built-in) need the paper's
        # pure-rolling kinematics (the precomputed trajectory); the paper vehicle's own creep
        # contact is the "other contact model" rows
        rolling = shipped.vehicle.contact.model == "pure_rolling"
        scenario = shipped if rolling else other_contact_model(shipped)
        log("bench: start-up ...")
        results["startup"] = bench_startup(paper_path)
        if not quick:
            results["codegen_cold_s"] = bench_codegen_cold(paper_path)
        from crane_sim.model.plant import CranePlant

        trajectory = CranePlant(scenario).trajectory  # warm: model, library, trajectory
        log("bench: offline reference ...")
        ref_opts = SolverOptions(method="RK45", rtol=1e-10, atol=1e-12)
        ref_result, reference = simulate_offline(
            replace(scenario, solver=ref_opts), trajectory=trajectory, record=True
        )
        offline = {
            "reference": {
                "rtol": ref_opts.rtol,
                "atol": ref_opts.atol,
                "loop_s": ref_result.loop,
                "rhs_evaluations": ref_result.rhs_evaluations,
            }
        }
        if not quick:
            chk_opts = SolverOptions(method="scipy-DOP853", rtol=1e-10, atol=1e-12)
            _, check = simulate_offline(
                replace(scenario, solver=chk_opts), trajectory=trajectory, record=True
            )
            offline["reference_check"] = _errors(check, reference)
        log("bench: offline built-in and paper method ...")
        opts = scenario.solver or SolverOptions()
        offline["built_in"], _ = bench_offline(
            scenario, repeat, "built-in", opts.method, opts.rtol, opts.atol, trajectory, reference
        )
        offline["paper_method"], _ = bench_offline(
            scenario, repeat, "paper", "scipy-RK45", 1e-3, 1e-4, trajectory, reference
        )
        log("bench: offline, the other contact model ...")
        other = other_contact_model(scenario) if rolling else shipped
        for leveling, key in ((None, "other_contact"), (False, "other_contact_leveling_off")):
            offline[key], _ = bench_offline(
                other,
                repeat,
                other.vehicle.contact.model,
                opts.method,
                opts.rtol,
                opts.atol,
                None,
                None,
                leveling=leveling,
            )
        offline["leveling_off"], _ = bench_offline(
            scenario,
            repeat,
            "leveling off",
            opts.method,
            opts.rtol,
            opts.atol,
            trajectory,
            None,
            leveling=False,
        )
        results["offline"] = offline
        log("bench: offline run with bag ...")
        results["offline_bag"] = bench_offline_bag(paper_path, tmp, duration)
        log("bench: lockstep graph and its floor ...")
        results.update(bench_lockstep(quick, tmp))
        log(f"bench: realtime graph ({3 if quick else 60} s) ...")
        results["realtime"] = bench_realtime(tmp, quick)
        log("bench: scaling ...")
        results["track_length"] = bench_track_length(tmp, [1, 2] if quick else [1, 2, 4])
        results["study"] = bench_study(quick, tmp)
    return _finish(results, started, out_json)


def _finish(results: dict[str, Any], started: float, out_json: Path | None) -> dict[str, Any]:
    """The bench's wall time, the load at its end and the table into ``results``; written to
    ``out_json`` when given."""
    results["bench_wall_s"] = time.perf_counter() - started
    results["machine"]["load_average_end"] = os.getloadavg()
    results["table"] = table(results)
    if out_json is not None:
        out_json.write_text(json.dumps(results, indent=2, default=float))
    return results


#: the sections ``--section NAME`` runs alone: (quick, working directory) -> its results
#: (bench.json keys and their figures)
SECTIONS: dict[str, Callable[[bool, Path], dict[str, Any]]] = {
    "lockstep": bench_lockstep,
    "realtime": lambda quick, tmp: {"realtime": bench_realtime(tmp, quick)},
    "study": lambda quick, tmp: {"study": bench_study(quick, tmp)},
}


def run_section(
    section: str, quick: bool, out_json: Path | None, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """``--section NAME``: that section of ``run`` alone (a HIL check on a bench machine,
    the study throughput, without the minutes of the rest); its JSON holds only it."""
    results: dict[str, Any] = {
        "machine": {"cores": os.cpu_count(), "load_average_start": os.getloadavg()},
        "quick": quick,
        "section": section,
    }
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crane_bench_") as tmp_name:
        log(f"bench: {section} ...")
        results.update(SECTIONS[section](quick, Path(tmp_name)))
    return _finish(results, started, out_json)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m crane_sim.tools.bench", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="one repetition, short scenarios (a smoke test, not a measurement)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=None,
        help="repetitions of the offline runs (default 5, quick 1)",
    )
    parser.add_argument("--json", default=str(REPO / "bench.json"), help="output file")
    parser.add_argument(
        "--section",
        choices=("all", *SECTIONS),
        default="all",
        help="run one section alone (study: the Dask study throughput; realtime: the 60 s "
        "realtime graph under load with the machine floor; lockstep: the 3 lockstep graph "
        "runs and the lockstep floor; the table then has only its "
        "rows, and --json is written only when given explicitly)",
    )
    args = parser.parse_args(argv)
    explicit_json = args.json if "--json" in (argv or sys.argv) else None
    repeat = args.repeat or (1 if args.quick else 5)
    log = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    if args.section != "all":
        out = Path(explicit_json) if explicit_json else None
        results = run_section(args.section, args.quick, out, log)
        ran = f"the {args.section} section"
    else:
        results = run(args.quick, repeat, Path(args.json), log=log)
        ran = f"lockstep {len(results.get('lockstep', []))} run(s), realtime 1 run"
    print(results["table"])
    machine = results["machine"]
    print(
        f"\n{results['bench_wall_s']:.0f} s; "
        f"load average {machine['load_average_start'][0]:.2f} "
        f"at start, {machine['load_average_end'][0]:.2f} at end "
        f"({machine['cores']} cores); {ran}; written "
        f"{args.json if args.section == 'all' else explicit_json}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
