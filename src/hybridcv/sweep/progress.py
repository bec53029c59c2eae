"""What a study run has done so far, shared by every executor: the progress bar (runs done,
fractional while an ensemble trains, with ETA, on stderr) and the tally (:class:`SweepResult`)."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path


class ProgressBar:
    """A tqdm bar over runs; ``enabled``: True, False (no bar; notes still go to stderr) or None
    (only when stderr is a terminal)."""

    def __init__(self, total: int, initial: int, enabled: bool | None, desc: str):
        self.value = float(initial)
        self._bar = None
        if enabled is False:
            return
        from tqdm.auto import tqdm

        self._bar = tqdm(total=total, initial=initial, desc=desc, unit="run", file=sys.stderr,
                         smoothing=0.0, dynamic_ncols=True, mininterval=0.5,
                         disable=None if enabled is None else False,
                         bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total} runs "
                                    "[{elapsed}<{remaining}{postfix}]")

    def set(self, value: float) -> None:
        """Move the bar to ``value`` runs (never backwards)."""
        value = max(value, self.value)
        if self._bar is not None and value > self.value:
            self._bar.update(value - self.value)
        self.value = value

    def note(self, text: str) -> None:
        """A line on stderr that does not break the bar."""
        if self._bar is not None and not self._bar.disable:
            self._bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


@dataclass
class SweepResult:
    """What a :func:`hybridcv.sweep.executors.run_study` call did."""

    study_dir: Path
    planned_runs: int = 0
    already_done: int = 0
    trained: int = 0
    tasks_run: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    wall_time_s: float = 0.0
    #: runs of the newly trained ones that diverged (status "diverged")
    diverged: int = 0
    #: ``(task id, holder, runs)`` of tasks another writer was training (left to it)
    left: list[tuple[str, str, int]] = field(default_factory=list)
    #: damaged records moved aside (to ``<study>/damaged/``) and trained again
    moved_aside: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failed

    def add(self, out: dict, n_missing: int) -> None:
        """Count what :func:`hybridcv.sweep.worker.run_task` returned for a task."""
        if out.get("left_to"):
            self.left.append((out["task_id"], out["left_to"], n_missing))
            return
        self.trained += out["trained"]
        self.tasks_run += 1
        self.diverged += out.get("diverged", 0)
        self.moved_aside += out.get("moved_aside", [])
