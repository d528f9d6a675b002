"""``crane-sim vehicle check`` and the stability gate of ``crane-sim run`` (in-process)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from crane_sim.cli.main import main

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "config" / "vehicles" / "ns1600a.yaml"
PAPER_VEHICLE = REPO / "config" / "vehicles" / "ns1600a-paper.yaml"
PAPER_SCENARIO = REPO / "config" / "scenarios" / "paper.yaml"


def _round1(tmp_path: Path) -> Path:
    """The round-1 calibration (unstable upright with the paper's 64 t load, issue 14) as a
    scenario file: the paper scenario on the paper vehicle with the round-1 values."""
    veh = yaml.safe_load(PAPER_VEHICLE.read_text())
    dyn = veh["dynamics"]
    dyn["chassis"].update(mass=110000.0, inertia=[3.0e5, 4.0e6, 4.0e6], cg=[0.5, 0.0, 2.8])
    dyn["primary_spring"]["stiffness"] = 0.9e6
    dyn["secondary_spring"].update(coil_stiffness=1.0e6, pad_stiffness=1.0e7)
    (tmp_path / "round1.yaml").write_text(yaml.safe_dump(veh))
    scen = yaml.safe_load(PAPER_SCENARIO.read_text())
    scen["vehicle"] = str(tmp_path / "round1.yaml")
    path = tmp_path / "round1-scenario.yaml"
    path.write_text(yaml.safe_dump(scen))
    return path


def test_check_default_vehicle_json(capsys):
    assert main(["vehicle", "check", str(DEFAULT), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["stable"] is True
    assert len(data["modes"]) == 7
    for mode in data["modes"]:
        assert {"frequency_hz", "damping_ratio", "description"} <= set(mode)
        assert mode["damping_ratio"] >= 0.05
    static = data["static"]
    assert len(static["axle_loads"]) == 8 and len(static["wheel_loads"]) == 8
    assert len(static["primary_deflections"]) == 8 and len(static["hinge_swing_deg"]) == 2


def test_check_scenario_takes_its_load_and_load_mass_overrides(capsys):
    assert main(["vehicle", "check", str(PAPER_SCENARIO), "--json"]) == 0
    loaded = json.loads(capsys.readouterr().out)
    assert main(["vehicle", "check", str(PAPER_SCENARIO), "--json", "--load-mass", "0"]) == 0
    empty = json.loads(capsys.readouterr().out)
    assert loaded["load"]["mass"] == 64000.0 and empty["load"]["mass"] == 0.0
    assert sum(loaded["static"]["axle_loads"]) - sum(
        empty["static"]["axle_loads"]
    ) == pytest.approx(64000.0 * 9.81, rel=1e-6)


def test_check_text_output(capsys):
    assert main(["vehicle", "check", str(PAPER_VEHICLE)]) == 0
    out = capsys.readouterr().out
    assert "STABLE upright" in out and "axle loads" in out and "chassis/plate roll" in out


def test_check_unstable_vehicle_exits_1(tmp_path, capsys):
    path = _round1(tmp_path)
    assert main(["vehicle", "check", str(path)]) == 1
    assert "UNSTABLE upright" in capsys.readouterr().out
    assert main(["vehicle", "check", str(path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["stable"] is False
    assert any(m["damping_ratio"] < 0 for m in data["modes"])


def test_check_bad_inputs_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["vehicle", "check", str(DEFAULT), "--load-mass", "-5"])
    assert err.value.code == 2
    veh = yaml.safe_load(DEFAULT.read_text())
    del veh["dynamics"]
    (tmp_path / "geometry-only.yaml").write_text(yaml.safe_dump(veh))
    capsys.readouterr()
    assert main(["vehicle", "check", str(tmp_path / "geometry-only.yaml")]) == 2
    err_text = capsys.readouterr().err.strip()
    assert "dynamics" in err_text and "\n" not in err_text


def test_run_refuses_an_unstable_vehicle(tmp_path, capsys):
    path = _round1(tmp_path)
    out = tmp_path / "bag"
    assert main(["run", "--scenario", str(path), "--mode", "offline", "--out", str(out)]) == 2
    err_text = capsys.readouterr().err.strip()
    assert "\n" not in err_text and "unstable upright" in err_text
    assert "chassis/plate roll" in err_text and "--allow-unstable" in err_text
    assert not out.exists()
    assert (
        main(
            [
                "run",
                "--scenario",
                str(path),
                "--mode",
                "offline",
                "--out",
                str(out),
                "--duration",
                "0.2",
                "--allow-unstable",
            ]
        )
        == 0
    )
    assert out.exists()


@pytest.mark.unit
def test_a_closed_output_pipe_ends_quietly_with_141(monkeypatch, capsys):
    """`crane-sim vehicle check FILE | head -3`: the reader goes away, the command stops
    with 128 + SIGPIPE and no traceback."""
    import io
    import os
    import sys

    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader (head) has gone
    saved = os.dup(1)
    try:
        with capsys.disabled():
            os.dup2(write_end, 1)
            monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(os.fdopen(1, "wb", closefd=False)))
            code = main(["vehicle", "check", str(PAPER_VEHICLE)])
            sys.stdout.flush()  # what the interpreter does at exit: must not raise again
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(write_end)
    assert code == 141
