"""Issue 27, the rough edges that need the node graph: Ctrl-C on a lockstep run (from a
terminal, and from a script that ignores SIGINT), two runs into one --out at once, and the
Fast DDS shared-memory files a run leaves. ``crane-sim run --mode lockstep`` in a subprocess,
in a process group of its own: a terminal's Ctrl-C is SIGINT to the whole foreground group."""

from __future__ import annotations

import fcntl
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from process_table import ctrl_c_line, live_processes, still_running
from scenario_util import REPO, short_scenario

pytestmark = pytest.mark.graph

TS = 0.04  # s, paper.yaml's sampling period
SHM = Path("/dev/shm")
#: Fast DDS's shared-memory segment and port lock files (as its ``fastdds shm clean`` knows them)
SHM_LOCK = re.compile(r"^(fastdds|fastrtps)_(port\d{1,5}|[0-9a-z]{16})_(el|sl)$")


#: a start-up wait's notice (issue 38: every wait past 2 s says what it waits for), not a result
WAIT_NOTICE = re.compile(r"crane-sim run: (plant: )?waiting ")


def run_lines(stderr: str) -> list[str]:
    """The command's own lines (``crane-sim run: ...``) but its wait notices."""
    return [
        l
        for l in stderr.splitlines()
        if l.startswith("crane-sim run:") and not WAIT_NOTICE.match(l)
    ]


def start_run(
    scenario: Path,
    out: Path,
    ignore_sigint: bool = False,
    mode: str = "lockstep",
    link: str = "dds",
) -> subprocess.Popen:
    """``crane-sim run --mode MODE --link LINK`` in its own process group (its nodes have
    sessions of their own: nodes/graph.py start_process);
    ``ignore_sigint``: as a script's background job starts it (SIGINT ignored, inherited)."""

    def setup() -> None:
        if ignore_sigint:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    return subprocess.Popen(
        [
            *("crane-sim", "run", "--scenario", str(scenario), "--mode", mode),
            *("--link", link, "--out", str(out)),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=setup,
    )


def wait_for_samples(
    out: Path, proc: subprocess.Popen, seconds: float = 120.0, mode: str = "lockstep"
) -> None:
    """Until the plant has run for a while (its log says it started, or the offline bag's
    file has its first chunk, then 3 s of wall)."""
    log = out.parent / f"{out.name}.logs" / "plant.log"
    deadline = time.monotonic() + seconds

    def started() -> bool:
        if mode != "offline":
            return log.is_file() and "run of" in log.read_text(errors="replace")
        return any(p.stat().st_size > 0 for p in out.glob("*.mcap"))

    while not started():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the plant did not start"
        time.sleep(0.1)
    time.sleep(3.0)


def plant_published_states(log: Path) -> int:
    """How many /crane/state samples the plant says it published (its last log line)."""
    line = [l for l in log.read_text().splitlines() if l.startswith("plant: published")][-1]
    return int(re.search(r"(?:^|[ /,])state=(\d+)", line.removeprefix("plant: published"))[1])


def state_count(bag: Path) -> int:
    """/crane/state messages in the bag, counted by the mcap library from the file itself."""
    from mcap.reader import make_reader

    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as stream:
        return sum(1 for _ in make_reader(stream).iter_messages(topics=["/crane/state"]))


@pytest.fixture
def long_scenario(tmp_path) -> Path:
    # 1200 s simulated: far longer than a run covers (lockstep about 20x, offline about 40x
    # real time) in the 3 s the test lets it run before the interrupt. Leveling off: with it
    # on, the springs-only paper vehicle of before issue 34 overturned (105 s).
    track = {"gauge": 1.435, "segments": [{"type": "straight", "length": 14000.0}]}
    return short_scenario(tmp_path, 1200.0, track=track, leveling={"enabled": False})


@pytest.mark.parametrize(
    ("mode", "ignore_sigint"),
    [("lockstep", False), ("lockstep", True), ("offline", False)],
    ids=["terminal", "script", "offline"],
)
def test_ctrl_c_on_a_lockstep_run_ends_with_one_line_and_the_report(
    long_scenario, tmp_path, mode, ignore_sigint
):
    out = tmp_path / "bag"
    proc = start_run(long_scenario, out, ignore_sigint, mode)
    try:
        wait_for_samples(out, proc, mode=mode)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends the foreground group
        _stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    logs = "".join(p.read_text(errors="replace") for p in tmp_path.glob("bag.logs/*.log"))
    assert "Traceback" not in stderr + logs and "context is invalid" not in stderr + logs, (
        stderr + logs
    )
    assert proc.returncode == 130, stderr
    lines = run_lines(stderr)
    assert len(lines) == 1, stderr
    found = re.fullmatch(
        r"crane-sim run: interrupted at t = (\d+\.\d+) s; bag closed, (\d+) samples", lines[0]
    )
    assert found, lines[0]
    assert (out / "metadata.yaml").is_file()
    samples = state_count(out)
    assert int(found.group(2)) == samples > 10  # 3 s of lockstep run is many periods
    # the bag's samples are t = 0, ts, ..., (samples - 1) ts, none lost (reliable QoS): the
    # line's t, that of the last one, printed to 1 ms (half a unit: 0.5 ms)
    assert abs(float(found.group(1)) - (samples - 1) * TS) <= 0.5e-3 + 1e-9
    report = json.loads((out / "plant_report.json").read_text())
    assert report["interrupted"] is True
    assert report["periods"] >= samples - 1


def run_processes(tmp_path: Path, run_pid: int | None = None) -> dict[int, str]:
    """{pid: command line} of the live processes of a run, from the process table: those
    whose command line names ``tmp_path`` (the run's command, the recorder's output, the
    plant's report) and the children of ``run_pid`` (the controller, whose parameters file
    may be a shipped one)."""
    return {
        p.pid: p.cmdline
        for p in live_processes()
        if str(tmp_path) in p.cmdline or (run_pid is not None and p.ppid == run_pid)
    }


#: s from the signal to the command's exit that a loaded 2-core host is allowed (measured on
#: an idle one, 2026-12-24: about 1 s in lockstep and realtime, docs/reliability.md); the
#: target is 2 s, this bound only catches a stop that waits for something (a timeout)
STOP_BOUND_S = 15.0


@pytest.mark.parametrize(
    ("mode", "sig", "target"),
    [
        ("lockstep", signal.SIGTERM, "pid"),
        ("realtime", signal.SIGTERM, "pid"),
        ("offline", signal.SIGTERM, "pid"),
        ("lockstep", signal.SIGINT, "pid"),
        ("realtime", signal.SIGINT, "pid"),
        ("realtime", signal.SIGTERM, "group"),
        ("realtime", signal.SIGINT, "group"),
        ("lockstep-can", signal.SIGTERM, "pid"),
        ("realtime-can", signal.SIGINT, "group"),
    ],
    ids=lambda v: getattr(v, "name", v),
)
def test_a_signal_to_the_run_or_its_group_closes_the_bag_and_ends_its_nodes(
    long_scenario, tmp_path, mode, sig, target
):
    """SIGINT or SIGTERM to the crane-sim process alone (``kill PID``: a supervisor, systemd)
    or to its group (Ctrl-C, ``kill -- -PGID``): the run ends with the one interrupt line, a
    closed bag, 128 + the signal, and no process of it left in the process table."""
    out = tmp_path / "bag"
    mode, _, link = mode.partition("-")
    proc = start_run(long_scenario, out, mode=mode, link=link or "dds")
    try:
        wait_for_samples(out, proc, mode=mode)
        run = run_processes(tmp_path, proc.pid)
        # the command and its 3 nodes (and the loopback CAN bus)
        assert (
            len(run)
            == {"offline": 1, "dds": 4, "can": 5}[mode if mode == "offline" else link or "dds"]
        ), run
        sent = time.monotonic()
        (os.kill if target == "pid" else os.killpg)(proc.pid, sig)
        _stdout, stderr = proc.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + sig, stderr
    assert took < STOP_BOUND_S, took
    lines = run_lines(stderr)
    assert len(lines) == 1 and "bag closed" in lines[0], stderr
    assert "Traceback" not in stderr, stderr
    assert (out / "metadata.yaml").is_file()
    assert state_count(out) > 10
    assert json.loads((out / "plant_report.json").read_text())["interrupted"] is True
    if mode != "offline":
        # every sample the plant published is in the bag, the last ones too: the plant
        # waits for the recorder's acks before it exits (rclpy's handler, which shut its
        # context down at once, lost the last sample in one loaded run in four)
        assert plant_published_states(tmp_path / "bag.logs" / "plant.log") == state_count(out)
    # the nodes were stopped and reaped before the command exited: none is left
    assert still_running(run) == set()
    assert run_processes(tmp_path) == {}


def test_a_second_signal_ends_the_run_at_once_and_its_nodes_follow(long_scenario, tmp_path):
    """The second signal kills the command at once (its default action, docs/reliability.md);
    its nodes get SIGTERM as their parent dies and end by themselves, the recorder closing
    the bag, so nothing is left running. The recorder is held (SIGSTOP) so that the second
    signal surely comes while the command still closes the graph: once the plant is gone."""
    out = tmp_path / "bag"
    proc = start_run(long_scenario, out, mode="lockstep")
    try:
        wait_for_samples(out, proc)
        nodes = run_processes(tmp_path, proc.pid)
        assert len(nodes) == 4, nodes
        (recorder,) = [pid for pid, cmd in nodes.items() if "crane_sim.nodes.recorder" in cmd]
        (plant,) = [pid for pid, cmd in nodes.items() if "crane_sim.nodes.plant" in cmd]
        os.kill(recorder, signal.SIGSTOP)
        os.kill(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + 60.0
        while plant in run_processes(tmp_path):
            assert time.monotonic() < deadline, "the first signal did not stop the plant"
            time.sleep(0.05)
        assert proc.poll() is None  # still closing: it waits for the held recorder
        os.kill(proc.pid, signal.SIGTERM)
        proc.communicate(timeout=10)
        os.kill(recorder, signal.SIGCONT)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGTERM  # killed by it: no handler any more
    deadline = time.monotonic() + 30.0
    while still_running(nodes) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert still_running(nodes) == set()
    assert (out / "metadata.yaml").is_file()  # the recorder closed it on its SIGTERM


def test_a_second_run_into_the_same_out_refuses_at_once(tmp_path):
    scenario = short_scenario(tmp_path, 1.0)
    out = tmp_path / "bag"
    first = start_run(scenario, out)
    # Once the first run holds the output's lock, stop it there (SIGSTOP: its nodes go on, it
    # keeps the lock) so that the second run meets it writing, however loaded the machine is
    # (a sleep instead let a fresh clone's first run end before the second came: "exists").
    lock = tmp_path / ".bag.lock"
    deadline = time.monotonic() + 120.0
    while not (lock.exists() and lock.read_text().strip() == str(first.pid)):
        assert first.poll() is None, "the first run ended before taking the lock"
        assert time.monotonic() < deadline, "the first run never took the output's lock"
        time.sleep(0.02)
    os.kill(first.pid, signal.SIGSTOP)
    try:
        args = ["--scenario", str(scenario), "--mode", "lockstep", "--out", str(out)]
        second = subprocess.run(
            ["crane-sim", "run", *args],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert second.returncode == 2, second.stderr
    err = second.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crane-sim run: error: ") and "writing" in err[0], (
        err
    )
    # one run's logs: a plant, a controller and a recorder log, the first run's
    logs = sorted(p.name for p in (tmp_path / "bag.logs").glob("*.log"))
    assert logs == ["controller.log", "plant.log", "recorder.log"]
    assert "published" in (tmp_path / "bag.logs" / "plant.log").read_text()


def _zombies() -> set[str]:
    """Fast DDS shared-memory lock files in /dev/shm that no live process holds (its own
    ``fastdds shm clean`` test: the owner holds an flock on the lock file while it lives)."""
    found = set()
    for name in os.listdir(SHM):
        if not SHM_LOCK.match(name):
            continue
        try:
            with open(SHM / name, "ab") as handle:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except FileNotFoundError:
            continue
        except OSError:
            continue  # held: in use
        found.add(name)
    return found


def test_a_lockstep_run_leaves_no_shared_memory_behind(tmp_path):
    scenario = short_scenario(tmp_path, 0.4)
    before = _zombies()
    proc = subprocess.run(
        [
            "crane-sim",
            "run",
            "--scenario",
            str(scenario),
            "--mode",
            "lockstep",
            "--out",
            str(tmp_path / "bag"),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    # files of processes that are gone, not there before the run: the run's own leftovers
    # (other users' leftovers made while it ran are cleaned too: cleaning is by owner alive)
    assert _zombies() - before == set()


def test_ctrl_c_during_a_study_stops_its_workers_quietly_and_resume_runs_the_rest(tmp_path):
    import yaml

    scenario = short_scenario(tmp_path, 1.0)
    speeds = [20, 24, 28, 32, 36, 40, 44, 48, 52, 56, 60, 64]
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({"scenario": str(scenario), "vary": {"speed_kmh": speeds}}))
    out = tmp_path / "out"
    argv = ["crane-sim", "study", str(study), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(
        argv,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 240
        while not list((out / "variants").glob("*.json")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no variant finished"
            time.sleep(0.1)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    line = ctrl_c_line(proc)
    found = re.fullmatch(
        r"crane-sim study: interrupted; (\d+) of (\d+) variants done, saved in (.+) "
        r"\(the same command resumes\)",
        line,
    )
    assert found and int(found.group(2)) == len(speeds) and found.group(3) == str(out), line
    done = len(list((out / "variants").glob("*.json")))
    assert int(found.group(1)) == done < len(speeds)
    again = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"({len(speeds) - done} run now" in again.stdout, again.stdout


def test_a_plant_without_a_controller_says_what_it_waits_for_and_names_it(tmp_path):
    """The plant alone (no controller, no recorder), as `ros2 run crane_sim plant` started
    first: it says at once what it waits for, and at its startup_timeout names the missing
    controller, not counts."""
    import sys

    scenario = short_scenario(tmp_path, 0.4)
    start = time.monotonic()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_sim.nodes.plant",
            "--ros-args",
            "-p",
            f"scenario:={scenario}",
            "-p",
            "startup_timeout:=3.0",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert time.monotonic() - start < 60
    assert proc.returncode == 1, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if "plant" in l]
    waiting = [l for l in lines if "plant: waiting" in l]
    assert waiting and "controller" in waiting[0], proc.stderr
    assert "Traceback" not in proc.stderr
    (timeout,) = [l for l in lines if "startup_timeout" in l]
    assert "no controller" in timeout and "/crane/cylinder_setpoint" in timeout, timeout


def test_sweep_takes_loads_in_kg_as_every_other_mass(tmp_path):
    import csv

    scenario = short_scenario(tmp_path, 0.4)
    out = tmp_path / "sweep"
    proc = subprocess.run(
        [
            "crane-sim",
            "sweep",
            "--scenario",
            str(scenario),
            "--speeds",
            "30",
            "--loads",
            "64000",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    with open(out / "results.csv", newline="") as handle:
        (row,) = list(csv.DictReader(handle))
    assert float(row["load.mass"]) == 64000.0  # kg, as the scenario's load.mass
    assert row["status"] == "ok", row


def test_check_controller_without_a_controller_names_what_is_missing(tmp_path):
    """No controller on the (test's own, empty) domain: while it waits (6 s) the check says
    for what (issue 38: after 2 s), then the one error line gives the plant's reason (no
    controller, the topic), not its count of what it published."""
    from crane_sim.nodes.graph import DomainLease

    with DomainLease() as lease:
        proc = subprocess.run(
            ["crane-sim", "check-controller", "--seconds", "1", "--startup-timeout", "6"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=120,
            env=dict(os.environ, ROS_DOMAIN_ID=str(lease.domain)),
        )
    assert proc.returncode == 1, proc.stderr
    waiting, line = [l for l in proc.stderr.splitlines() if l.startswith("crane-sim check-")]
    assert waiting == (
        "crane-sim check-controller: waiting up to 6 s for a controller (nobody publishes "
        "/crane/cylinder_setpoint yet; start one first, see 'crane-sim check-controller --help') "
        f"on ROS_DOMAIN_ID={lease.domain}"
    ), waiting
    assert line.startswith("crane-sim check-controller: error: "), line
    assert "no controller" in line and "/crane/cylinder_setpoint" in line, line
