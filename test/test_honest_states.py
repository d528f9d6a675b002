"""Issue 38, items 2-4 (unit layer): what bags say about themselves (an empty topic is not
truncation, a failed run's leftover named with the command that clears it, one message per
kind of existing --out), a bag that covers part of its run, and the messages of the waits
and quantities a user reads. The command line called in-process, as ``crane-sim`` calls it."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest
from scenario_util import REPO, short_scenario

from crane_sim.cli.main import EXIT_BAD_INPUT, main

pytestmark = pytest.mark.unit


def error_line(capsys, command: str) -> str:
    """The command's one stderr line ``crane-sim COMMAND: error: ...``."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"crane-sim {command}: error: "), err
    return err[0]


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    """A 2 s offline run's bag (50 samples), made once."""
    root = tmp_path_factory.mktemp("bag")
    scenario = short_scenario(root, 2.0)
    out = root / "on"
    assert main(["run", "--scenario", str(scenario), "--mode", "offline", "--out", str(out)]) == 0
    return out


# ---------------------------------------------------------------- an empty topic (item 2)
def test_an_empty_topic_is_listed_with_zero_messages_not_called_truncated(tmp_path, capsys):
    """A bag whose /crane/controller_config was registered but never published (a hardware
    unit publishes none): mcap reads it whole, so bag info lists it with 0 messages."""
    from mcap.reader import make_reader

    from crane_sim.io import topics as tp
    from crane_sim.io.bag import BagWriter, serialize

    out = tmp_path / "bag"
    with BagWriter(out) as writer:
        writer.add_topic(tp.CONTROLLER_CONFIG.name, tp.CONTROLLER_CONFIG.msgtype)
        writer.add_topic("/crane/note", "std_msgs/msg/String")
        for k in range(3):
            msg = _string(f"note {k}")
            writer.write("/crane/note", k * 40_000_000, serialize(msg, "std_msgs/msg/String"))
    # the independent reading: mcap's own reader, message by message
    with open(next(out.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        counts: dict[str, int] = {}
        for _schema, channel, _message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        channels = {c.topic for c in reader.get_summary().channels.values()}
    assert counts == {"/crane/note": 3} and tp.CONTROLLER_CONFIG.name in channels
    assert main(["bag", "info", str(out)]) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    assert "truncated" not in captured.out + captured.err
    rows = {tuple(line.split()[:2]) for line in captured.out.splitlines()}
    assert (tp.CONTROLLER_CONFIG.name, "0") in rows and ("/crane/note", "3") in rows, captured.out
    assert main(["bag", "repair", str(out)]) == 0
    assert "complete, nothing to repair" in capsys.readouterr().out


def _string(text: str):
    from crane_sim.io.msgtypes import writer_typestore

    return writer_typestore().types["std_msgs/msg/String"](data=text)


# ---------------------------------------------------------------- --out (item 2)
def _run_into(out: Path, scenario: Path, *extra: str) -> int:
    return main(
        ["run", "--scenario", str(scenario), "--mode", "offline", "--out", str(out), *extra]
    )


def test_each_kind_of_existing_out_has_its_own_message_and_nothing_is_touched(
    bag, tmp_path, capsys
):
    scenario = short_scenario(tmp_path, 0.4)
    plain = tmp_path / "plain"
    plain.write_text("a user's file\n")
    empty = tmp_path / "empty"
    empty.mkdir()
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("a user's notes\n")
    existing = tmp_path / "existing"
    shutil.copytree(bag, existing)
    lines = {}
    for name, out in (("file", plain), ("empty", empty), ("other", other), ("bag", existing)):
        before = sorted(p.name for p in out.iterdir()) if out.is_dir() else out.read_text()
        assert _run_into(out, scenario) == EXIT_BAD_INPUT
        lines[name] = error_line(capsys, "run")
        after = sorted(p.name for p in out.iterdir()) if out.is_dir() else out.read_text()
        assert after == before, name
    assert "an existing file, not a bag directory" in lines["file"], lines["file"]
    assert "an empty folder" in lines["empty"] and f"rmdir {empty}" in lines["empty"]
    assert "a folder that is not a bag" in lines["other"], lines["other"]
    assert "output bag already exists" in lines["bag"], lines["bag"]
    assert f"crane-sim bag remove {existing}" in lines["bag"], lines["bag"]
    assert len({line.split(": error: ", 1)[1].split(":", 1)[1] for line in lines.values()}) == 4
    # --overwrite replaces only a bag a failed run marked: this one is not
    assert _run_into(existing, scenario, "--overwrite") == EXIT_BAD_INPUT
    assert "replaces only a bag that a failed run marked" in error_line(capsys, "run")
    assert (existing / "metadata.yaml").is_file()


def test_a_failed_runs_bag_is_named_and_cleared_by_the_commands_it_names(bag, tmp_path, capsys):
    """A bag marked failed (the marker crane-sim run leaves on a node's failure): a rerun
    names it and both commands it gives work (--overwrite, bag remove)."""
    from crane_sim.io.bag import FAILED_MARKER, mark_failed

    scenario = short_scenario(tmp_path, 0.4)
    out = tmp_path / "bench"
    shutil.copytree(bag, out)
    logs = tmp_path / "bench.logs"
    logs.mkdir()
    (logs / "plant.log").write_text("plant: startup_timeout\n")
    mark_failed(out, "plant exited with code 1: plant: startup_timeout: no heartbeat")
    assert (out / FAILED_MARKER).read_text().startswith("plant exited with code 1")
    assert main(["bag", "info", str(out)]) == 0
    said = capsys.readouterr().out
    assert "left by a failed run: plant exited with code 1" in said, said
    assert _run_into(out, scenario) == EXIT_BAD_INPUT
    line = error_line(capsys, "run")
    assert "the bag of a failed run (plant exited with code 1" in line, line
    assert f"'crane-sim bag remove {out}'" in line and "--overwrite" in line, line
    # --overwrite: the failed bag replaced by this run's
    assert _run_into(out, scenario, "--overwrite") == 0
    capsys.readouterr()
    assert not (out / FAILED_MARKER).exists() and (out / "metadata.yaml").is_file()
    assert json.loads((out / "plant_report.json").read_text())["simulated_s"] == pytest.approx(
        0.4, abs=1e-9
    )
    # bag remove: the bag and its run's logs, and nothing that is not a bag
    mark_failed(out, "recorder exited with code -9")
    assert main(["bag", "remove", str(out)]) == 0
    assert not out.exists() and not logs.exists()
    assert f"removed {out}" in capsys.readouterr().out
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep\n")
    assert main(["bag", "remove", str(other)]) == EXIT_BAD_INPUT
    assert "not a bag" in error_line(capsys, "bag remove")
    assert (other / "notes.txt").read_text() == "keep\n"


# ------------------------------------------------------- a bag that covers part (item 3)
def test_analyze_warns_when_a_bag_covers_less_than_its_run(bag, tmp_path, capsys):
    """The 2 s bag cut as a killed recorder leaves it (the file ends inside its data) and
    repaired: analyze says it covers part of the run; the whole bag gets no such warning."""
    from mcap.reader import make_reader

    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    (cut / "metadata.yaml").unlink()
    (mcap,) = cut.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    assert main(["bag", "repair", str(cut)]) == 0
    capsys.readouterr()
    with open(mcap, "rb") as stream:  # the repaired bag's last sample, as mcap reads it
        last = max(m.log_time for _s, _c, m in make_reader(stream).iter_messages(["/crane/state"]))
    assert last * 1e-9 < 2.0 - 0.1
    assert main(["analyze", str(cut), "--out", str(tmp_path / "report_cut")]) == 0
    err = capsys.readouterr().err
    (warning,) = [l for l in err.splitlines() if "covers" in l]
    assert f"the bag covers t = 0.000 .. {last * 1e-9:.3f} s of its run's 2.000 s" in warning
    assert main(["analyze", str(bag), "--out", str(tmp_path / "report_whole")]) == 0
    assert "covers" not in capsys.readouterr().err


def test_a_cut_short_run_records_the_span_it_was_to_cover(tmp_path, capsys):
    """--duration 0.4 of a 2 s scenario: the bag says it was to cover 0.4 s, so analyze does
    not call it partial."""
    scenario = short_scenario(tmp_path, 2.0)
    out = tmp_path / "short"
    assert _run_into(out, scenario, "--duration", "0.4") == 0
    from crane_sim.analysis.config import read_configuration

    assert read_configuration(out).duration_s == pytest.approx(0.4, abs=1e-12)
    capsys.readouterr()
    assert main(["analyze", str(out), "--out", str(tmp_path / "report")]) == 0
    assert "covers" not in capsys.readouterr().err


# ----------------------------------------------------------------- what is said (item 4)
def test_make_help_gives_make_laws_its_time():
    import re

    makefile = (REPO / "Makefile").read_text()
    (line,) = [l for l in makefile.splitlines() if "make laws   -" in l]
    # a time and the date it was measured
    assert re.search(r"about \d+ (s|min) .*measured \d{4}-\d{2}-\d{2}", line), line


def test_vehicle_hunting_names_the_growth_rate_and_its_sign(capsys):
    """The least damped mode's figure is named (growth rate: amplitude ~ exp(rate t)) with
    what its sign means and its 1/e time."""
    import re

    assert main(["vehicle", "hunting", str(REPO / "config/scenarios/paper.yaml"),
                 "--speeds-kmh", "40"]) == 0  # fmt: skip
    (row,) = [l for l in capsys.readouterr().out.splitlines() if "km/h: least damped" in l]
    found = re.search(
        r"least damped mode: growth rate ([-+]\d+\.\d+) 1/s \(< 0: decays, to 1/e in (\S+) s\)",
        row,
    )
    assert found, row
    rate, e_time = float(found[1]), float(found[2])
    assert rate < 0 and e_time == pytest.approx(-1.0 / rate, rel=2e-3)


def test_a_graph_start_up_wait_says_what_it_waits_for_after_two_seconds():
    """run_graph's start-up waits (the recorder's bag, its match to the controller, the CAN
    bus): past WAIT_NOTICE_S the callback gets what is awaited and the limit. The condition
    comes true only once it has been said, so the wait is as long as the notice needs."""
    from crane_sim.nodes import graph

    said: list[tuple[float, str]] = []
    start = time.monotonic()
    graph._wait_until(
        lambda: bool(said),
        [],
        60.0,
        "recorder did not open its bag",
        (
            lambda line: said.append((time.monotonic() - start, line)),
            "the recorder to open its bag",
        ),
    )
    ((after, line),) = said
    assert line == "waiting up to 60 s for the recorder to open its bag"
    assert after >= graph.WAIT_NOTICE_S == 2.0


def test_the_plants_wait_is_taken_from_its_log_until_it_runs(tmp_path):
    from crane_sim.nodes.graph import _plant_waiting

    log = tmp_path / "plant.log"
    log.write_text(
        "plant: waiting up to 30 s for 1 more subscriber(s) of /crane/inclinometer (1 of 2)\n"
        "[INFO] [1.0] [plant]: plant: waiting for a viewer on ws://127.0.0.1:8765\n"
    )
    assert _plant_waiting(log) == (
        "plant: waiting up to 30 s for 1 more subscriber(s) of /crane/inclinometer (1 of 2)"
    )
    log.write_text(log.read_text() + "[INFO] [2.0] [plant]: plant: lockstep run of x started\n")
    assert _plant_waiting(log) is None
