"""The lockstep floor (crane_sim.tools.lockstep_floor): the plant, controller and recorder
roles over DDS (or the controller on the loopback CAN bus) run the asked number of lockstep
periods, every setpoint answers its own sample and the recorder receives every message of
every period; bad arguments are refused in one line. No timing is asserted (the bench
reports it)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from process_table import live_processes

from crane_sim.io import topics as tp
from crane_sim.tools.lockstep_floor import WARMUP_PERIODS, measure_floor

#: what one lockstep period carries: the plant's five topics and the controller's two
PERIOD_TOPICS = {
    tp.CLOCK.name,
    tp.INCLINOMETER.name,
    tp.LINKAGE_ANGLE.name,
    tp.STATE.name,
    tp.MARKERS.name,
    tp.CYLINDER_SETPOINT.name,
    tp.LEVELING_STATUS.name,
}


@pytest.mark.graph
def test_floor_runs_every_period_matched_and_recorded(tmp_path):
    periods = 40
    total = WARMUP_PERIODS + periods
    figures = measure_floor(periods, 0.0002, 0.00005, tmp_path)
    assert figures["periods"] == periods
    assert figures["setpoints_matched"] == total
    assert figures["setpoints_other"] == 0
    assert figures["statuses"] == total
    assert figures["recorded"] == dict.fromkeys(PERIOD_TOPICS, total)
    assert figures["all_matched"] and figures["all_recorded"]
    # the real message bytes of a sample: markers are a MarkerArray of the whole crane
    assert figures["message_bytes"][tp.MARKERS.name] > figures["message_bytes"][tp.STATE.name]
    assert figures["ms_per_period_p50"] > 0 and figures["rtf"] > 0


@pytest.mark.graph
def test_can_floor_runs_every_period_matched_and_recorded(tmp_path):
    """The CAN lockstep's floor: per period SYNC and two TPDOs out, the unit's setpoint frame
    with that SYNC's counter back, and the recorder has the plant's five topics, the decoded
    setpoint and the four frames (three sent, one received) of every period."""
    periods = 40
    total = WARMUP_PERIODS + periods
    figures = measure_floor(periods, 0.0002, 0.00005, tmp_path, link="can")
    assert figures["link"] == "can"
    assert figures["setpoints_matched"] == total and figures["setpoints_other"] == 0
    plant_topics = PERIOD_TOPICS - {tp.LEVELING_STATUS.name}
    assert figures["recorded"] == {
        **dict.fromkeys(plant_topics, total),
        tp.CAN_FRAMES.name: 4 * total,
    }
    assert figures["all_matched"] and figures["all_recorded"]
    # the bus server and the unit on it were stopped with the rest
    port = str(figures["can_port"])
    assert not [
        p.cmdline for p in live_processes() if f":{port}/" in p.cmdline or f"-p {port}" in p.cmdline
    ]


@pytest.mark.unit
@pytest.mark.parametrize(
    ("periods", "plant_work", "controller_work", "word"),
    [
        (0, 0.0, 0.0, "periods"),
        (2.5, 0.0, 0.0, "periods"),
        (10, -1e-4, 0.0, "plant_work_s"),
        (10, 0.0, float("nan"), "controller_work_s"),
        (10, 0.0, 0.0, "link"),
    ],
)
def test_floor_refuses_bad_arguments(tmp_path, periods, plant_work, controller_work, word):
    link = "vcan" if word == "link" else "dds"
    with pytest.raises(ValueError, match=word) as err:
        measure_floor(periods, plant_work, controller_work, tmp_path, link=link)
    assert "\n" not in str(err.value)
    assert not list(tmp_path.iterdir())  # refused before anything started


@pytest.mark.graph
def test_floor_command_refuses_zero_periods_in_one_line():
    out = subprocess.run(
        [sys.executable, "-m", "crane_sim.tools.lockstep_floor", "measure", "--periods", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "lockstep floor: periods must be an integer >= 1 (got 0)"
    ]
    assert out.stdout == ""
