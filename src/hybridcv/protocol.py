"""Protocols: every choice that the paper's text and the authors' code disagree on, as one named,
validated value (docs/method.md §12).

A protocol fixes, for the runs it describes:

* the network: the encoding's scaling layout (``legacy_block_scaling``, A4) and the CV-layer
  amplitude initialisation (``amplitude_init``, A5) of a hybrid; the activation after the
  classical input layer (``input_activation``, A13);
* the training: Adam's learning rate (A7), the L1 and L2 weights on the CV-layer amplitudes
  (A6) and the stratification of the 700/300 split (``split``, A15);
* the report: the statistic that stands for a run (``"max"``: the maximum validation accuracy
  over epochs 1..N, the caption of Fig. 3; ``"final"``: the last epoch's), the checkpoint that
  stands for "untrained" in Fig. 2a/b (``untrained_epoch``: 0, or 6 = after six epochs) and the
  one of the trained panels, Fig. 2c/d (``trained_epoch``).

Two are packaged (``hybridcv/configs/protocols/*.toml``): ``paper-text`` (what the paper's text
says; every default of hybridcv) and ``paper-code`` (the authors' code behind the figures, read
file@commit and line; each choice's evidence is part of the protocol, :attr:`Protocol.evidence`).
A protocol file of one's own has the same keys (:func:`load_protocol` takes a path).

The network and training settings enter the runs' specs and training configs, and so their run
ids; the report settings change no run. A record names its protocol (``"protocol"``); records
written before protocols existed are matched to a packaged protocol by their settings
(:func:`match_protocol`).
"""

from __future__ import annotations

import functools
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from hybridcv.data import DEFAULT_SPLIT, check_split
from hybridcv.io import read_input_text

__all__ = ["DEFAULT_PROTOCOL", "STATISTICS", "Protocol", "load_protocol", "match_protocol",
           "packaged_protocols"]

#: the protocol of a run that names none: the paper's text (hybridcv's defaults)
DEFAULT_PROTOCOL = "paper-text"
#: what may stand for a run in the report: its maximum validation accuracy over epochs 1..N, or
#: the last epoch's
STATISTICS = ("max", "final")
#: the keys of a protocol file, by table
HYBRID_KEYS = ("legacy_block_scaling", "amplitude_init")
CLASSICAL_KEYS = ("input_activation",)
TRAIN_KEYS = ("learning_rate", "l1", "l2", "split")
REPORT_KEYS = ("statistic", "untrained_epoch", "trained_epoch")
TOP_KEYS = ("name", "description", "hybrid", "classical", "train", "report", "evidence")
MAX_EPOCH = 1_000_000


def _fail(where: str, msg: str) -> ValueError:
    return ValueError(f"{where}: {msg}")


def _number(where: str, v: Any, minimum: float = 0.0, strict: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(where, f"expected a finite number, got {v!r}")
    if v < minimum or (strict and v == minimum):
        raise _fail(where, f"expected a number {'>' if strict else '>='} {minimum:g}, got {v!r}")
    return float(v)


def _epoch(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_EPOCH:
        raise _fail(where, f"expected an epoch, an integer in [0, {MAX_EPOCH}], got {v!r}")
    return v


@dataclass(frozen=True)
class Protocol:
    """A named set of the choices of docs/method.md §12 (see the module docstring).

    The defaults are the paper's text (:data:`DEFAULT_PROTOCOL`)."""

    name: str = DEFAULT_PROTOCOL
    description: str = field(default="", compare=False)
    legacy_block_scaling: bool = False
    amplitude_init: str = "uniform"
    input_activation: str = "relu"
    learning_rate: float = 1e-3
    l1: float = 0.01
    l2: float = 0.0
    split: str = DEFAULT_SPLIT
    statistic: str = "max"
    untrained_epoch: int = 0
    #: ``None``: the last epoch
    trained_epoch: int | None = 195
    #: choice -> where it comes from (a paper line, or file @ commit and line)
    evidence: tuple[tuple[str, str], ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        where = f"protocol {self.name!r}"
        if not isinstance(self.legacy_block_scaling, bool):
            raise _fail(where, f"legacy_block_scaling must be true or false, got "
                               f"{self.legacy_block_scaling!r}")
        if self.amplitude_init not in ("uniform", "constant"):
            raise _fail(where, f"amplitude_init {self.amplitude_init!r} not in "
                               "['constant', 'uniform']")
        if self.input_activation not in ("relu", "linear"):
            raise _fail(where, f"input_activation {self.input_activation!r} not in "
                               "['linear', 'relu']")
        object.__setattr__(self, "learning_rate",
                           _number(f"{where}: learning_rate", self.learning_rate, strict=True))
        for k in ("l1", "l2"):
            object.__setattr__(self, k, _number(f"{where}: {k}", getattr(self, k)))
        try:
            check_split(self.split)
        except ValueError as exc:
            raise _fail(where, str(exc)) from None
        if self.statistic not in STATISTICS:
            raise _fail(where, f"statistic {self.statistic!r} not in {list(STATISTICS)}")
        _epoch(f"{where}: untrained_epoch", self.untrained_epoch)
        if self.trained_epoch is not None:
            _epoch(f"{where}: trained_epoch", self.trained_epoch)

    # ---- what it sets --------------------------------------------------------------------------
    def spec_options(self, kind: str) -> dict[str, Any]:
        """The spec settings of a network of ``kind`` (``"hybrid"`` or ``"classical"``)."""
        if kind == "hybrid":
            return {"legacy_block_scaling": self.legacy_block_scaling,
                    "amplitude_init": self.amplitude_init}
        return {"input_activation": self.input_activation}

    def train_settings(self) -> dict[str, Any]:
        """The :class:`~hybridcv.train.loop.TrainConfig` settings it fixes."""
        return {"learning_rate": self.learning_rate, "l1": self.l1, "l2": self.l2,
                "split": self.split}

    def figure_epochs(self, epochs: int) -> tuple[int, int]:
        """``(untrained, trained)``: the epochs of Fig. 2a/b and 2c/d for a run of ``epochs``
        epochs (each at most ``epochs``; the trained one defaults to the last)."""
        trained = epochs if self.trained_epoch is None else min(self.trained_epoch, epochs)
        return min(self.untrained_epoch, epochs), trained

    def checkpoint_epochs(self, epochs: int) -> tuple[int, ...]:
        """The epochs whose parameters a run must keep for the figures, besides 0 and the last
        (which every record holds)."""
        return tuple(sorted(set(self.figure_epochs(epochs)) - {0, epochs}))

    def settings(self) -> dict[str, Any]:
        """Every setting, by table (the file's schema, without the evidence)."""
        return {"name": self.name, "description": self.description,
                "hybrid": self.spec_options("hybrid"),
                "classical": self.spec_options("classical"),
                "train": self.train_settings(),
                "report": {"statistic": self.statistic, "untrained_epoch": self.untrained_epoch,
                           **({} if self.trained_epoch is None
                              else {"trained_epoch": self.trained_epoch})}}

    def matches(self, spec: Mapping[str, Any], train_config: Mapping[str, Any]) -> bool:
        """Whether a run of ``spec`` trained with ``train_config`` (record dicts) follows this
        protocol's network and training settings."""
        want = self.spec_options(str(spec.get("kind")))
        defaults = Protocol().spec_options(str(spec.get("kind")))
        if any(spec.get(k, defaults[k]) != v for k, v in want.items()):
            return False
        base = Protocol().train_settings()
        return all(train_config.get(k, base[k]) == v for k, v in self.train_settings().items())

    @property
    def evidence_of(self) -> dict[str, str]:
        return dict(self.evidence)


def protocol_from_dict(d: Mapping[str, Any], where: str = "protocol") -> Protocol:
    """A protocol from its file's table (the schema of the packaged files)."""
    if not isinstance(d, Mapping):
        raise _fail(where, f"a protocol is a table, got {type(d).__name__}")
    unknown = sorted(k for k in d if k not in TOP_KEYS)
    if unknown:
        raise _fail(where, f"unknown key(s) {', '.join(map(repr, unknown))}; allowed: "
                           f"{', '.join(TOP_KEYS)}")
    kw: dict[str, Any] = {}
    for table, keys in (("hybrid", HYBRID_KEYS), ("classical", CLASSICAL_KEYS),
                        ("train", TRAIN_KEYS), ("report", REPORT_KEYS)):
        t = d.get(table, {})
        if not isinstance(t, Mapping):
            raise _fail(f"{where}: {table}", f"expected a table, got {t!r}")
        bad = sorted(k for k in t if k not in keys)
        if bad:
            raise _fail(f"{where}: {table}", f"unknown key(s) {', '.join(map(repr, bad))}; "
                                             f"allowed: {', '.join(keys)}")
        kw.update(t)
    evidence = d.get("evidence", {})
    if not (isinstance(evidence, Mapping)
            and all(isinstance(k, str) and isinstance(v, str) for k, v in evidence.items())):
        raise _fail(f"{where}: evidence", "expected a table of strings (choice = source)")
    for k in ("name", "description"):
        if k in d and not isinstance(d[k], str):
            raise _fail(f"{where}: {k}", f"expected a string, got {d[k]!r}")
    name = d.get("name", "custom")
    return Protocol(name=name, description=d.get("description", ""),
                    evidence=tuple(sorted(evidence.items())), **kw)


@functools.cache
def packaged_protocols() -> dict[str, Any]:
    """The protocol files shipped with hybridcv (``hybridcv/configs/protocols/*.toml``), by
    name."""
    folder = resources.files("hybridcv") / "configs" / "protocols"
    try:
        entries = list(folder.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    return {e.name[:-5]: e for e in entries if e.name.endswith(".toml")}


def load_protocol(source: str | os.PathLike | Protocol | None = None) -> Protocol:
    """A packaged protocol by name (``paper-text``, ``paper-code``), or a protocol TOML file by
    path; ``None`` is :data:`DEFAULT_PROTOCOL`. ``ValueError`` naming the argument and the
    packaged protocols when it names neither, or naming the key of a bad file."""
    if isinstance(source, Protocol):
        return source
    text = DEFAULT_PROTOCOL if source is None else os.fspath(source)
    if text in packaged_protocols():
        return _packaged(text)
    return _load_file(text)


@functools.cache
def _packaged(name: str) -> Protocol:
    return _load_file(name)


def _load_file(text: str) -> Protocol:
    packaged = packaged_protocols()
    if text in packaged:
        body, where = packaged[text].read_text(encoding="utf-8"), f"<packaged protocol {text}>"
    elif text.endswith(".toml") and Path(text).is_file():
        body, where = read_input_text(text), text
    else:
        raise ValueError(f"protocol {text!r} is neither a packaged protocol "
                         f"({', '.join(sorted(packaged)) or 'none'}) nor a protocol file "
                         "(*.toml)")
    try:
        table = tomllib.loads(body)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where} is not valid TOML: {exc}") from None
    table.setdefault("name", Path(text).stem)
    return protocol_from_dict(table, where)


def match_protocol(spec: Mapping[str, Any], train_config: Mapping[str, Any]) -> str | None:
    """The name of the packaged protocol whose network and training settings a run follows
    (``paper-text`` first), or ``None`` (a run of its own settings)."""
    names = sorted(packaged_protocols(), key=lambda n: (n != DEFAULT_PROTOCOL, n))
    for name in names:
        if load_protocol(name).matches(spec, train_config):
            return name
    return None
