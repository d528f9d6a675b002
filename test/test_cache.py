"""The cache of compiled libraries and tables: the user's cache directory, else a per-user
directory under the system's temporary one; a read-only home never fails a run."""

import os
import tempfile

import pytest

from crane_sim.model.cache import cache_dir


@pytest.mark.unit
def test_cache_dir_is_xdg_cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "crane_sim"
    assert cache_dir().is_dir()


@pytest.mark.unit
def test_unwritable_cache_falls_back_to_the_temporary_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", "/proc/crane_sim_no_such_dir")  # cannot be created
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert cache_dir() == tmp_path / f"crane_sim-cache-{os.getuid()}"


@pytest.mark.slow  # builds and compiles every library into the empty fallback (~10 s)
def test_a_run_with_an_unwritable_cache_builds_into_the_fallback(tmp_path, monkeypatch):
    from scenario_util import short_scenario

    from crane_sim.io.scenario import load_scenario
    from crane_sim.model.plant import CranePlant

    monkeypatch.setenv("XDG_CACHE_HOME", "/proc/crane_sim_no_such_dir")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plant = CranePlant(load_scenario(short_scenario(tmp_path, duration=0.2)))
    plant.step(0.0)
    fallback = tmp_path / f"crane_sim-cache-{os.getuid()}"
    assert any(fallback.glob("crane_lateral_*.so"))  # the paper vehicle's creep library
    assert any(fallback.glob("crane_model_*.so"))  # the compiled equations of motion
