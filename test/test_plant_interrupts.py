"""The plant node's own SIGINT/SIGTERM handling (crane_sim.nodes.plant): an interrupt raises
KeyboardInterrupt in the loop as Ctrl-C does, except inside a held section (a message
published and counted), where it is raised when the section ends; after the first, both
signals take their default action again (a second one kills). The graph-level behaviour (the
bag holds every sample the plant counts) is test_rough_edges_graph's signal test."""

from __future__ import annotations

import os
import signal

import pytest

from crane_sim.nodes import plant


@pytest.fixture
def plant_handlers(monkeypatch):
    """The plant's handlers installed for SIGINT and SIGTERM; pytest's restored after."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    monkeypatch.setattr(plant, "SIGNALLED", [])
    monkeypatch.setattr(plant, "_HELD", [0, False])
    for sig in saved:
        signal.signal(sig, plant._interrupt_on_signals)
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _held_section(sig: int, done: list[str]) -> None:
    """A held section during which ``sig`` comes; ``done``: what ran, in order."""
    with plant.interrupts_held():
        os.kill(os.getpid(), sig)  # delivered to this, the main, thread at once
        done.append("published")
        done.append("counted")
    done.append("after the section")


def _signal_then_go_on(sig: int, done: list[str]) -> None:
    os.kill(os.getpid(), sig)
    done.append("went on")


def _nested_sections(done: list[str]) -> None:
    with plant.interrupts_held():
        with plant.interrupts_held():
            os.kill(os.getpid(), signal.SIGINT)
            done.append("inner")
        done.append("outer")


@pytest.mark.unit
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_an_interrupt_inside_a_held_section_waits_for_its_end(plant_handlers, sig):
    done: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        _held_section(sig, done)
    assert done == ["published", "counted"]
    assert [sig] == plant.SIGNALLED
    # the first signal restored the default actions: a second one kills the plant at once
    assert signal.getsignal(signal.SIGINT) == signal.SIG_DFL
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


@pytest.mark.unit
def test_an_interrupt_outside_a_section_is_raised_at_once(plant_handlers):
    done: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        _signal_then_go_on(signal.SIGTERM, done)
    assert done == []
    assert [signal.SIGTERM] == plant.SIGNALLED


@pytest.mark.unit
def test_nested_sections_raise_once_at_the_outermost_end(plant_handlers):
    done: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        _nested_sections(done)
    assert done == ["inner", "outer"]
    assert plant._HELD == [0, False]
