"""Keeping a realtime loop on time (ROS-free): no garbage-collector pauses, and real-time
scheduling (SCHED_FIFO) for every thread of the process where the OS grants it.

Used by the plant node's realtime loop and by the controller node (its wake-up path: the
middleware's receive threads and the callback that turns a sensor pair into a setpoint) when
they run on the wall clock. Under a competing load a SCHED_OTHER thread that wakes up waits
for the CPU behind it for milliseconds; a SCHED_FIFO thread preempts it at once. The policy
is set on every thread the process has when the section starts (rclpy's and the DDS
middleware's: receive, event, discovery threads), and threads they start later inherit it.
The other threads get one priority step above the thread that enters the section (the loop's):
a loop that polls for its answer does not keep its own receive thread, woken on the same CPU,
from delivering it.

Granted to root, to a process with CAP_SYS_NICE, or to a user with an rtprio limit at least
the priority asked (``ulimit -r``, /etc/security/limits.conf ``@realtime - rtprio 20``).
Where it is not granted the section still freezes the collector, runs at normal priority and
says so in one line (:attr:`RealtimeSection.warning`).
"""

from __future__ import annotations

import contextlib
import gc
import os
import threading
from collections.abc import Callable
from types import TracebackType

#: SCHED_FIFO priority asked for by default, the plant's loop (1..99; 10: above every normal
#: task, below the kernel's threaded IRQ handlers, which run at 50)
FIFO_PRIORITY = 10
#: the controller's default: one above the plant's loop, which polls (spins) while the
#: setpoint is due, so that the callback that computes it is never queued behind that poll
#: (SCHED_FIFO threads of equal priority do not preempt each other)
CONTROLLER_PRIORITY = FIFO_PRIORITY + 1

SetScheduler = Callable[[int, int, "os.sched_param"], None]


class RealtimeSection:
    """Context for a realtime loop: the garbage collector is frozen (everything allocated
    so far moved to the permanent generation) and disabled, and every thread of the process
    asks for SCHED_FIFO: the calling thread at ``priority`` (0: do not ask), the others one
    step above (at most 99); both undone on exit.

    ``fifo``: whether the OS granted SCHED_FIFO (to every thread); ``warning``: when it was
    asked for and not granted, one line saying why and what runs instead (else None).
    ``setscheduler``: ``os.sched_setscheduler`` (replaceable in tests)."""

    def __init__(
        self,
        priority: int = FIFO_PRIORITY,
        setscheduler: SetScheduler | None = None,
    ) -> None:
        if not 0 <= priority <= 99:
            raise ValueError(f"realtime priority: must be in [0, 99] (got {priority})")
        self.priority = priority
        self.fifo = False
        self.warning: str | None = None
        self.threads = 0
        """threads set to SCHED_FIFO."""
        self._set = setscheduler or os.sched_setscheduler
        self._gc_was_enabled = False
        self._changed: list[tuple[int, int, int]] = []  # (tid, policy, priority) before

    def __enter__(self) -> RealtimeSection:
        self._gc_was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        if self.priority > 0:
            self._request_fifo()
        return self

    def _request_fifo(self) -> None:
        if not hasattr(os, "SCHED_FIFO"):
            self.warning = "realtime: SCHED_FIFO is not available here; normal priority"
            return
        loop = threading.get_native_id()
        helpers = os.sched_param(min(99, self.priority + 1))
        try:
            for tid in _thread_ids():
                param = os.sched_param(self.priority) if tid in (0, loop) else helpers
                try:
                    before = (
                        tid,
                        os.sched_getscheduler(tid),
                        os.sched_getparam(tid).sched_priority,
                    )
                    self._set(tid, os.SCHED_FIFO, param)
                except ProcessLookupError:  # the thread ended meanwhile
                    continue
                self._changed.append(before)
        except OSError as exc:  # PermissionError: no CAP_SYS_NICE and no rtprio limit
            self._restore()
            self.warning = (
                f"realtime: SCHED_FIFO priority {self.priority} not granted "
                f"({exc.strerror or exc}; needs CAP_SYS_NICE or an rtprio limit >= "
                f"{self.priority}, e.g. ulimit -r {self.priority}): normal priority"
            )
            return
        self.fifo = True
        self.threads = len(self._changed)

    def _restore(self) -> None:
        """Back to the policy each changed thread had."""
        for tid, policy, priority in reversed(self._changed):
            with contextlib.suppress(OSError):
                self._set(tid, policy, os.sched_param(priority))
        self._changed = []

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._restore()
        gc.unfreeze()
        if self._gc_was_enabled:
            gc.enable()

    def describe(self) -> str:
        """One line for the log: what the section got."""
        if self.fifo:
            return (
                f"realtime: SCHED_FIFO priority {self.priority} on {self.threads} threads "
                f"(the loop's; the others {min(99, self.priority + 1)}), garbage collector frozen"
            )
        return self.warning or "realtime: normal priority (not asked), garbage collector frozen"


def _thread_ids() -> list[int]:
    """The ids of this process's threads (Linux /proc; elsewhere: the calling thread, 0)."""
    try:
        return sorted(int(name) for name in os.listdir("/proc/self/task"))
    except OSError:
        return [0]
