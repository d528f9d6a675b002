"""The command line's one progress bar (tqdm on stderr) for runs, analysis and studies.

Silent when stderr is not a terminal (CI, pipes, logs): tqdm's ``disable=None``; tqdm is then
not even imported (it costs a run about 0.05 s). The bar replaces the old line per 10 %.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")


class _SilentBar:
    """What a disabled tqdm bar does (nothing drawn), without importing tqdm."""

    def __init__(self, total: float) -> None:
        self.total = total
        self.n = 0.0

    def update(self, amount: float) -> None:
        self.n += amount

    def close(self) -> None:
        pass


def _terminal() -> bool:
    """stderr is a terminal (tqdm's ``disable=None`` rule)."""
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty is not None and isatty())


class ProgressBar:
    """A bar from 0 to ``total`` (in ``unit``), moved to absolute positions."""

    def __init__(self, total: float, desc: str, unit: str = "s"):
        self._bar: Any
        if not _terminal():
            self._bar = _SilentBar(total)
            return
        from tqdm import tqdm

        self._bar = tqdm(
            total=total,
            desc=desc,
            unit=unit,
            file=sys.stderr,
            disable=None,
            leave=False,
            dynamic_ncols=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} "
            "{unit} [{elapsed}<{remaining}]",
        )

    def to(self, position: float) -> None:
        """Move the bar to ``position`` (clamped to the total)."""
        position = min(max(position, 0.0), float(self._bar.total))
        if position > self._bar.n:
            self._bar.update(position - self._bar.n)

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def fraction_callback(bar: ProgressBar, items: list[str]) -> Callable[[str, float], None]:
    """A ``(label, fraction)`` callback (crane_sim.analysis.analyze) on a bar over ``items``:
    item i at fraction f is position i + f."""

    def report(label: str, fraction: float) -> None:
        bar.to(items.index(label) + fraction if label in items else fraction)

    return report


def progress_iter(iterable: Iterable[T], total: int, desc: str) -> Iterator[T]:
    """Iterate with a bar counting the items."""
    if not _terminal():
        yield from iterable
        return
    from tqdm import tqdm

    yield from tqdm(
        iterable,
        total=total,
        desc=desc,
        file=sys.stderr,
        disable=None,
        leave=False,
        dynamic_ncols=True,
    )
