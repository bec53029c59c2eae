"""What a long job has done so far, shared by every executor and every command that reports
progress: :class:`ProgressBar` (on stderr, in the form that fits where stderr goes) and the
tally of a study run (:class:`SweepResult`).

Three forms, one interface (:meth:`ProgressBar.set`, :meth:`~ProgressBar.done`,
:meth:`~ProgressBar.note`):

``"bar"``    a tqdm bar (stderr is a terminal, or the caller forces it);
``"lines"``  plain periodic lines for a log (stderr redirected): one when a unit of work
             finishes (a task of a study: ``train: 12/48 runs done (hybrid-M2-L1-c11)
             elapsed 0:00:12  eta 0:00:48``) and, in between, one each time another tenth of
             the whole is reached or :data:`LINE_INTERVAL_S` have passed, with the detail the
             worker gave (``epoch 40/200  loss 0.83  acc 0.71``); never a carriage return;
``"off"``    nothing (``--quiet``); notes still go to stderr.

This is the one home of progress output: nothing below :mod:`hybridcv.sweep` draws progress
or imports tqdm.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

Mode = Literal["bar", "lines", "off"]
#: seconds after which the ``lines`` form writes a line even without another tenth done
LINE_INTERVAL_S = 60.0
#: the ``lines`` form writes a line each time this fraction of the whole is done
LINE_STEP = 0.1


def _now() -> float:
    """The clock of the ``lines`` form (monotonic seconds; a test may replace it)."""
    return time.monotonic()


def progress_mode(enabled: bool | str | None, stream=None) -> Mode:
    """The form of progress for ``enabled``: ``True`` or ``"bar"`` a bar, ``False`` or ``"off"``
    nothing, ``"lines"`` plain lines, ``None`` (or ``"auto"``) a bar when ``stream`` (default
    ``sys.stderr``) is a terminal and plain lines otherwise."""
    if enabled is True or enabled == "bar":
        return "bar"
    if enabled is False or enabled == "off":
        return "off"
    if enabled == "lines":
        return "lines"
    if enabled is None or enabled == "auto":
        stream = sys.stderr if stream is None else stream
        try:
            return "bar" if stream.isatty() else "lines"
        except (AttributeError, ValueError):  # a closed or odd stream
            return "lines"
    raise ValueError(f"progress must be True, False, None, 'auto', 'bar', 'lines' or 'off', "
                     f"got {enabled!r}")


def format_duration(seconds: float) -> str:
    """``H:MM:SS`` of a non-negative duration (``?`` when unknown)."""
    if not seconds == seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _count(v: float) -> str:
    return f"{v:.0f}" if abs(v - round(v)) < 1e-9 else f"{v:.1f}"


class ProgressBar:
    """Progress over ``total`` units (``unit``: runs, curves) on stderr, starting at ``initial``
    (already done before this call, e.g. the runs of a resumed study).

    ``enabled``: see :func:`progress_mode` (``None``: a bar on a terminal, plain lines when
    stderr is redirected). ``desc`` starts every line and names the bar.
    """

    def __init__(self, total: float, initial: float = 0, enabled: bool | str | None = None,
                 desc: str = "", unit: str = "run", interval_s: float = LINE_INTERVAL_S):
        self.total = float(total)
        self.value = float(initial)
        self.initial = float(initial)
        self.desc = desc
        self.unit = unit
        self.mode: Mode = progress_mode(enabled)
        self.interval_s = float(interval_s)
        self._t0 = _now()
        self._last_line = self._t0
        self._next_step = self._step_after(self.value)
        self._ref: tuple[float, float] | None = None  # (time, value) of the first advance
        self._bar = None
        if self.mode == "bar":
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit,
                             file=sys.stderr, smoothing=0.0, dynamic_ncols=True,
                             mininterval=0.5, disable=False,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total} "
                                        f"{unit}s [{{elapsed}}<{{remaining}}{{postfix}}]")

    # ---- the lines form ------------------------------------------------------------------
    def _step_after(self, value: float) -> float:
        """The next multiple of ``LINE_STEP * total`` above ``value``."""
        if self.total <= 0:
            return float("inf")
        step = LINE_STEP * self.total
        return (int(value / step + 1e-9) + 1) * step

    def elapsed(self) -> float:
        """Seconds since this bar started."""
        return _now() - self._t0

    def eta(self) -> float:
        """Seconds left at the rate since the first advance of this session (so a first
        compilation does not count as work), else since the start; ``nan`` before anything is
        done."""
        left = max(self.total - self.value, 0.0)
        if self._ref is not None:
            t_ref, v_ref = self._ref
            if self.value > v_ref and _now() > t_ref:
                return left * (_now() - t_ref) / (self.value - v_ref)
        done = self.value - self.initial
        if done <= 0:
            return float("nan")
        return left * self.elapsed() / done

    def line(self, detail: str = "", finished: str = "") -> str:
        """One plain progress line: ``desc: [finished | detail  ]V/T units  elapsed  eta``."""
        pct = 100.0 * self.value / self.total if self.total > 0 else 100.0
        count = f"{_count(self.value)}/{_count(self.total)} {self.unit}s"
        what = f"{count} done ({finished})" if finished else f"{count} ({pct:.0f}%)"
        parts = [p for p in (detail, what) if p]
        parts += [f"elapsed {format_duration(self.elapsed())}",
                  f"eta {format_duration(self.eta())}"]
        return f"{self.desc}: " + "  ".join(parts) if self.desc else "  ".join(parts)

    def _print(self, text: str) -> None:
        print(text, file=sys.stderr, flush=True)
        self._last_line = _now()

    # ---- the interface -------------------------------------------------------------------
    def set(self, value: float, detail: str = "") -> None:
        """Move to ``value`` units done (never backwards); ``detail`` (``epoch 40/200  loss
        0.83``) says where the current unit stands, in the bar's postfix or the plain line."""
        value = max(float(value), self.value)
        advanced = value > self.value
        if advanced and self._ref is None:
            self._ref = (_now(), value)
        if self._bar is not None:
            if advanced:
                self._bar.update(value - self.value)
            if detail:
                self._bar.set_postfix_str(detail, refresh=False)
        self.value = value
        if self.mode == "lines" and advanced:
            now = _now()
            if value >= self._next_step or now - self._last_line >= self.interval_s:
                self._next_step = self._step_after(value)
                if value < self.total:  # the last line is done()'s
                    self._print(self.line(detail))

    def done(self, value: float, what: str = "") -> None:
        """A unit of work finished (``what``: a task id, a curve): move to ``value`` and, in the
        lines form, always write a line."""
        value = max(float(value), self.value)
        if self.mode == "lines":
            self.value = value
            self._next_step = self._step_after(value)
            self._print(self.line(finished=what or "-"))
            if self._ref is None:
                self._ref = (_now(), value)
            return
        if self._bar is not None:
            if value > self.value:
                self._bar.update(value - self.value)
            if what:
                self._bar.set_postfix_str(what, refresh=False)
        self.value = value

    def note(self, text: str) -> None:
        """A line on stderr that does not break the bar."""
        if self._bar is not None:
            self._bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def epoch_detail(epoch: int, epochs: int, metrics: object | None = None) -> str:
    """``epoch 40/200  loss 0.83  acc 0.71``: where an ensemble's training stands (loss and
    accuracy: the mean training loss and the mean validation accuracy over its seeds, when
    ``metrics``, an :class:`~hybridcv.train.loop.EpochMetrics` of numpy arrays, is given)."""
    text = f"epoch {epoch}/{epochs}"
    if metrics is None:
        return text
    import numpy as np

    for name, key in (("loss", "train_loss"), ("acc", "val_acc")):
        v = getattr(metrics, key, None)
        if v is None:
            continue
        v = np.asarray(v, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            text += f"  {name} {float(v.mean()):.3f}"
    return text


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
    #: records of a version this hybridcv cannot read (left alone: neither done nor retrained)
    unreadable: int = 0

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

    def to_dict(self) -> dict:
        """The tally as plain JSON-ready values (``--json`` of the training commands)."""
        return {"study_dir": str(self.study_dir), "planned_runs": self.planned_runs,
                "already_done": self.already_done, "trained": self.trained,
                "diverged": self.diverged, "tasks_run": self.tasks_run,
                "failed": [{"task_id": t, "error": m} for t, m in self.failed],
                "left_to_other_writers": [{"task_id": t, "holder": h, "runs": n}
                                          for t, h, n in self.left],
                "moved_aside": list(self.moved_aside), "unreadable": self.unreadable,
                "wall_time_s": round(self.wall_time_s, 3)}
