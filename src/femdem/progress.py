"""Progress bars for long runs (rich), silenced by ``--quiet`` or when stderr is not a terminal in CI."""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Iterator

_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Silence (or re-enable) every progress bar of this process."""
    global _QUIET
    _QUIET = bool(quiet)


def is_quiet() -> bool:
    return _QUIET or os.environ.get("FEMDEM_QUIET", "") not in ("", "0")


class _Null:
    def advance(self, steps: int = 1, **fields) -> None:
        pass

    def update(self, **fields) -> None:
        pass


class _Bar:
    def __init__(self, progress, task):
        self._progress = progress
        self._task = task

    def advance(self, steps: int = 1, **fields) -> None:
        self._progress.update(self._task, advance=steps, **fields)

    def update(self, **fields) -> None:
        self._progress.update(self._task, **fields)


@contextlib.contextmanager
def progress_bar(total: int, description: str, unit: str = "steps") -> Iterator[_Bar | _Null]:
    """A bar with count, rate, simulated-time field ``sim`` (string) and ETA.

    Use ``bar.advance(k, sim="1.2e-3 s")`` from the step loop (every few hundred steps is enough).
    """
    if is_quiet():
        yield _Null()
        return
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)
    from rich.console import Console

    if total:
        columns = [TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn(unit),
                   TextColumn("{task.fields[sim]}"), TextColumn("[cyan]{task.fields[rate]}"), TimeElapsedColumn(),
                   TextColumn("ETA"), TimeRemainingColumn()]
    else:   # open-ended runs (until failure): no bar, no ETA
        columns = [SpinnerColumn(), TextColumn("[bold]{task.description}"), TextColumn("{task.completed:,.0f} " + unit),
                   TextColumn("{task.fields[sim]}"), TextColumn("[cyan]{task.fields[rate]}"), TimeElapsedColumn()]
    console = Console(file=sys.stderr)
    with Progress(*columns, console=console, transient=False, refresh_per_second=4) as prog:
        task = prog.add_task(description, total=total or None, sim="", rate="")
        bar = _Bar(prog, task)
        yield _RateBar(bar, prog, task)


class _RateBar:
    """Adds a steps-per-second field computed from rich's own speed estimate."""

    def __init__(self, bar: _Bar, prog, task):
        self._bar = bar
        self._prog = prog
        self._task = task

    def advance(self, steps: int = 1, **fields) -> None:
        speed = self._prog.tasks[self._task].speed if self._task < len(self._prog.tasks) else None
        if speed:
            fields.setdefault("rate", f"{speed:,.0f} steps/s")
        self._bar.advance(steps, **fields)

    def update(self, **fields) -> None:
        self._bar.update(**fields)
