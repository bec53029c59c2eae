"""Study files: the TOML schema of a study, its validation, the packaged studies, and adapting a
packaged study to command-line settings (:func:`configure`, the small studies of ``hybridcv
compare`` and ``hybridcv cutoff-study``).

A study file (the packaged ``paper`` study, ``hybridcv/configs/paper.toml``, is the paper's
study, docs/method.md §4 and A8)::

    name = "paper"                  # [A-Za-z0-9_.-]+; default: the file's stem
    description = "..."             # optional, free text
    protocol = "paper-code"         # optional: a packaged protocol (paper-text, the default, or
                                    # paper-code) or a protocol file; its settings are the
                                    # defaults of [train] and of every group's spec keys
    output = "studies/paper"        # default "studies/<name>"; relative to the working directory
    chunk_size = 10                 # seeds per task (one vmapped ensemble); default 10

    [train]                         # TrainConfig fields, all optional (paper defaults)
    epochs = 200
    batch_size = 32
    learning_rate = 0.001
    l1 = 0.01
    l2 = 0.0                        # L2 weight on the CV-layer amplitudes (paper-code: 0.1)
    split = "integer"               # or "onehot": how the 700/300 split is stratified
    adam_eps = 1e-7
    gradient = "autodiff"           # or "parameter_shift" (hybrid groups only, no loss/shots)
    checkpoint_epochs = [1, 195]    # parameters also kept after these epochs ("last" allowed);
                                    # recorded only: not part of the run ids

    [beyond]                        # Physics and noise-aware bits, all optional (the paper's net)
    loss = 0.9                      # transmissivity after each CV layer (hybrid only)
    detector_efficiency = 0.95      # homodyne efficiency (hybrid only)
    shots = 100                     # N-shot readout (hybrid only)
    train_noise_bits = 6            # noise-aware training (both kinds)

    [[group]]                       # one or more groups; each is a grid modes x layers (x cutoffs)
    kind = "hybrid"                 # "hybrid" or "classical"
    modes = [2, 3]                  # an int or a list of ints >= 1
    layers = [1, 2, 3, 4, 5]
    cutoffs = [5, 8, 11]            # hybrid only (required there); ints >= 2
    seeds = 10                      # n (seeds 0..n-1) or an explicit list of distinct ints >= 0
    chunk_size = 10                 # optional per-group override
    # hybrid spec options: a_max, encoding_order, amplitude_init, legacy_block_scaling, dtype
    # classical spec options: input_activation

Every (kind, modes, layers, cutoff) may appear in one group only. Loading validates everything
and raises ``ValueError``/``TypeError`` naming the file, the key and the allowed values.

**Precedence.** A key of the file wins over its protocol; :func:`configure` (the command
line) wins over the file: its ``protocol`` replaces the file's and its settings, and its
``train``/``hybrid`` settings win over both.
"""

from __future__ import annotations

import os
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from hybridcv.io import read_input_text
from hybridcv.models.physics import Physics
from hybridcv.models.spec import make_spec
from hybridcv.models.vocab import KINDS
from hybridcv.protocol import Protocol, load_protocol
from hybridcv.sweep.study import DEFAULT_CHUNK_SIZE, SPEC_OPTIONS, Entry, Study, check_gradient
from hybridcv.train.config import TrainConfig
from hybridcv.train.description import Run
from hybridcv.train.guard import check_seed_count

__all__ = ["StudySource", "configure", "is_path_argument", "is_study_name", "load_study",
           "locate_study", "packaged_studies", "read_study_table", "resolve_study_path",
           "study_from_dict"]

TOP_KEYS = ("name", "description", "protocol", "output", "chunk_size", "train", "beyond",
            "group")
GROUP_KEYS = ("kind", "modes", "layers", "cutoffs", "seeds", "chunk_size")
#: the ``[train]`` keys (noise-aware training's bits are a ``[beyond]`` setting)
TRAIN_KEYS = tuple(f.name for f in fields(TrainConfig) if f.name != "train_noise_bits")
#: the ``[beyond]`` keys: the physics (record keys) and noise-aware training's bits
BEYOND_KEYS = ("loss", "detector_efficiency", "shots", "train_noise_bits")
TRAIN_INTS = ("epochs", "batch_size")
TRAIN_STRINGS = ("gradient", "split")
#: a study's name: letters, digits, '_', '.', '-', starting with a letter, digit or '_' (so
#: never '.', '..' or a hidden name: it becomes a folder name, studies/<name>)
_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


# ---- validation ------------------------------------------------------------------------------
def is_study_name(name: object) -> bool:
    """Whether ``name`` is a valid study name (:data:`_NAME_RE`)."""
    return isinstance(name, str) and _NAME_RE.fullmatch(name) is not None


def _fail(where: str, msg: str) -> ValueError:
    return ValueError(f"{where}: {msg}")


def _beyond(where: str, d: Any) -> tuple[Physics, float | None]:
    """Validate the ``[beyond]`` table: loss (the transmissivity after each layer) and
    detector_efficiency (in [0, 1]), shots (int >= 1) -- the
    :class:`~hybridcv.models.physics.Physics` -- and train_noise_bits (> 0)."""
    if not isinstance(d, Mapping):
        raise _fail(where, f"expected a table, got {d!r}")
    _check_keys(where, d, BEYOND_KEYS)
    try:
        physics = Physics.from_record(d)
        bits = d.get("train_noise_bits")
        if bits is not None:
            TrainConfig(train_noise_bits=bits)  # validates
        return physics, None if bits is None else float(bits)
    except (TypeError, ValueError) as exc:
        raise _fail(where, str(exc)) from exc


def _check_keys(where: str, table: Mapping[str, Any], allowed: Iterable[str]) -> None:
    allowed = tuple(allowed)
    unknown = sorted(k for k in table if k not in allowed)
    if unknown:
        raise _fail(where, f"unknown key(s) {', '.join(map(repr, unknown))}; allowed: "
                           f"{', '.join(allowed)}")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _int_list(where: str, v: Any, minimum: int) -> tuple[int, ...]:
    items = v if isinstance(v, list) else [v]
    if not items or not all(_is_int(x) and x >= minimum for x in items):
        raise _fail(where, f"expected an integer >= {minimum} or a non-empty list of them, "
                           f"got {v!r}")
    if len(set(items)) != len(items):
        raise _fail(where, f"repeated values in {v!r}")
    return tuple(items)


def _seeds(where: str, v: Any) -> tuple[int, ...]:
    if _is_int(v):
        if v < 1:
            raise _fail(where, f"a seed count must be >= 1, got {v}")
        check_seed_count(v, where)  # before a tuple of v seeds is built
        return tuple(range(v))
    if isinstance(v, list):
        check_seed_count(len(v), where)
        return _int_list(where, v, 0)
    raise _fail(where, f"expected a seed count n >= 1 (seeds 0..n-1) or a list of distinct "
                       f"integers >= 0, got {v!r}")


def _chunk(where: str, v: Any) -> int:
    if not (_is_int(v) and v >= 1):
        raise _fail(where, f"expected an integer >= 1 (seeds per task), got {v!r}")
    return v


def _protocol(where: str, v: Any) -> Protocol:
    if not isinstance(v, str):
        raise _fail(where, f"expected a protocol's name or a protocol file, got {v!r}")
    try:
        return load_protocol(v)
    except ValueError as exc:
        raise _fail(where, str(exc)) from None


def _train(where: str, v: Any, protocol: Protocol, noise_bits: float | None = None
           ) -> TrainConfig:
    if not isinstance(v, Mapping):
        raise _fail(where, f"expected a table of {', '.join(TRAIN_KEYS)}, got {v!r}")
    _check_keys(where, v, TRAIN_KEYS)
    kw = {**protocol.train_settings(), **v}
    for k in ("learning_rate", "l1", "l2", "adam_eps"):
        if k in kw and _is_int(kw[k]):
            kw[k] = float(kw[k])
    for k, x in kw.items():
        if k == "checkpoint_epochs":
            if not (isinstance(x, list) and all(_is_int(e) or e == "last" for e in x)):
                raise _fail(f"{where}.{k}", f"expected a list of epochs (integers or 'last'), "
                                            f"got {x!r}")
            kw[k] = tuple(x)
            continue
        want = ("an integer" if k in TRAIN_INTS else "a string" if k in TRAIN_STRINGS
                else "a number")
        ok = (_is_int(x) if k in TRAIN_INTS else isinstance(x, str) if k in TRAIN_STRINGS
              else isinstance(x, float))
        if not ok:
            raise _fail(f"{where}.{k}", f"expected {want}, got {x!r}")
    try:
        return TrainConfig(**kw, train_noise_bits=noise_bits)
    except (TypeError, ValueError) as exc:
        raise _fail(where, str(exc)) from None


def _protocol_spec_options(protocol: Protocol, kind: str) -> dict[str, Any]:
    """The protocol's spec settings of ``kind`` that differ from the spec's defaults (a study
    under the default protocol keeps the groups of its manifest unchanged)."""
    from hybridcv.models.spec import make_spec

    default = make_spec(kind, modes=1, layers=1).to_dict()
    return {k: v for k, v in protocol.spec_options(kind).items() if default.get(k) != v}


def _group(where: str, g: Any, default_chunk: int, protocol: Protocol, train: TrainConfig,
           physics: Physics) -> list[Entry]:
    if not isinstance(g, Mapping):
        raise _fail(where, f"expected a table, got {g!r}")
    kind = g.get("kind")
    if kind not in KINDS:
        raise _fail(f"{where}.kind", f"{kind!r} not in {list(KINDS)}"
                    if "kind" in g else f"missing; allowed: {list(KINDS)}")
    _check_keys(where, g, GROUP_KEYS + SPEC_OPTIONS[kind])
    for k in ("modes", "layers", "seeds"):
        if k not in g:
            raise _fail(where, f"missing required key {k!r}")
    modes = _int_list(f"{where}.modes", g["modes"], 1)
    layers = _int_list(f"{where}.layers", g["layers"], 1)
    seeds = _seeds(f"{where}.seeds", g["seeds"])
    chunk = _chunk(f"{where}.chunk_size", g.get("chunk_size", default_chunk))
    if kind == "hybrid":
        if "cutoffs" not in g:
            raise _fail(where, "hybrid groups need 'cutoffs' (a list of Fock cutoffs >= 2)")
        cutoffs: tuple[int | None, ...] = _int_list(f"{where}.cutoffs", g["cutoffs"], 2)
    else:
        if "cutoffs" in g:
            raise _fail(where, "'cutoffs' is for hybrid groups only")
        cutoffs = (None,)
    merged = {**_protocol_spec_options(protocol, kind),
              **{k: g[k] for k in SPEC_OPTIONS[kind] if k in g}}
    entries = []
    for m in modes:
        for layer in layers:
            for c in cutoffs:
                try:
                    spec = make_spec(kind, modes=m, layers=layer, cutoff=c, **merged)
                    run = Run(spec, train, physics, protocol)
                except (TypeError, ValueError) as exc:
                    raise _fail(where, str(exc)) from None
                entries.append(Entry(run, seeds, chunk))
    return entries


def study_from_dict(d: Mapping[str, Any], source: str | None = None,
                    default_name: str | None = None) -> Study:
    """Validate a study given as a dict in the TOML schema (see the module docstring)."""
    where = source or "study"
    if not isinstance(d, Mapping):
        raise TypeError(f"{where}: a study is a table, got {type(d).__name__}")
    _check_keys(where, d, TOP_KEYS)
    name = d.get("name", default_name)
    if not is_study_name(name):
        raise _fail(f"{where}: name", f"expected letters, digits, '_', '.', '-' (not starting "
                                      f"with '.' or '-'), got {str(name)[:80]!r}")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise _fail(f"{where}: description", f"expected a string, got {description!r}")
    output = d.get("output", f"studies/{name}")
    if not (isinstance(output, str) and output.strip()):
        raise _fail(f"{where}: output", f"expected a folder path, got {output!r}")
    chunk = _chunk(f"{where}: chunk_size", d.get("chunk_size", DEFAULT_CHUNK_SIZE))
    protocol = _protocol(f"{where}: protocol", d["protocol"]) if "protocol" in d else Protocol()
    physics, bits = _beyond(f"{where}: beyond", d.get("beyond", {}))
    train = _train(f"{where}: train", d.get("train", {}), protocol, bits)
    groups = d.get("group")
    if not (isinstance(groups, list) and groups):
        raise _fail(where, "needs at least one [[group]] table (kind, modes, layers, seeds)")
    kinds = [g.get("kind") for g in groups if isinstance(g, Mapping)]
    check_gradient(f"{where}: train.gradient", train, kinds, physics)
    entries: list[Entry] = []
    seen: dict[tuple, int] = {}
    for i, g in enumerate(groups):
        for e in _group(f"{where}: group[{i}]", g, chunk, protocol, train, physics):
            if e.key() in seen:
                raise _fail(f"{where}: group[{i}]", f"size {e.label} already comes from "
                                                    f"group[{seen[e.key()]}]")
            seen[e.key()] = i
            entries.append(e)
    return Study(name, tuple(entries), Path(output), chunk, description, source, train,
                 physics, protocol)


# ---- files and packaged studies --------------------------------------------------------------
def packaged_studies() -> dict[str, Any]:
    """Study files shipped with hybridcv (``hybridcv/configs/*.toml``), by name."""
    folder = resources.files("hybridcv") / "configs"
    try:
        entries = list(folder.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    return {e.name[:-5]: e for e in entries if e.name.endswith(".toml")}


def is_path_argument(source: str | os.PathLike) -> bool:
    """Whether a study argument is a path rather than a name: a :class:`~pathlib.Path`, or
    text that holds ``/`` (or the platform's separator) or ends in ``.toml``."""
    if isinstance(source, os.PathLike):
        return True
    text = str(source)
    seps = {"/", os.sep} | ({os.altsep} if os.altsep else set())
    return any(sep in text for sep in seps) or text.endswith(".toml")


@dataclass(frozen=True)
class StudySource:
    """What a study argument names (:func:`locate_study`): ``kind`` ``"packaged"`` (``name``
    is a study shipped with hybridcv), ``"file"`` (``path`` is a study TOML file) or
    ``"folder"`` (``path`` is a study folder; its ``study.json`` holds the study); ``note``
    says which was taken when the name also names a local file or folder, else ``None``."""

    kind: str
    name: str
    path: Path | None = None
    note: str | None = None


def locate_study(source: str | os.PathLike, packaged_only: bool = False) -> StudySource:
    """What a study argument names. A packaged study's name (``smoke``, ``paper.toml``) wins
    over a same-named local file or folder unless the argument is a path
    (:func:`is_path_argument`: ``./smoke``, ``studies/smoke``, ``my.toml``); the
    :attr:`StudySource.note` then says which was taken and how to get the other. Otherwise an
    existing file is a study file and an existing folder a study folder (not with
    ``packaged_only``). ``FileNotFoundError`` naming the argument and the packaged studies
    when it names nothing."""
    text = os.fspath(source)
    p = Path(text)
    packaged = packaged_studies()
    stem = text[:-5] if text.endswith(".toml") else text
    is_name = not isinstance(source, os.PathLike) and "/" not in stem and os.sep not in stem
    path_arg = is_path_argument(source)
    if is_name and stem in packaged and (packaged_only or not path_arg or not p.exists()):
        note = None
        if not packaged_only and p.exists():
            what = f"{text}/" if p.is_dir() else text
            kind = "folder" if p.is_dir() else "file"
            note = (f"study {text!r}: the packaged study (a local {kind} {what!r} exists; pass "
                    f"./{text} to use it)")
        return StudySource("packaged", stem, None, note)
    if not packaged_only:
        if p.is_file():
            return StudySource("file", p.stem, p)
        if p.is_dir():
            return StudySource("folder", p.name, p)
        if p.exists():  # a FIFO, a device: refused by name when read
            return StudySource("file", p.stem, p)
    names = ", ".join(sorted(packaged)) or "none"
    what = "packaged study" if packaged_only else "study file"
    raise FileNotFoundError(f"{what} {text!r} not found (packaged studies: {names})")


def resolve_study_path(source: str | Path, packaged_only: bool = False) -> tuple[str, str, str]:
    """``(display name, TOML text, default study name)`` of a file path or a packaged name
    (resolved by :func:`locate_study`: a packaged name wins over a same-named local file
    unless the argument is a path). A study folder is refused here (``FileNotFoundError``):
    ``hybridcv sweep run DIR`` reads its ``study.json`` instead."""
    src = locate_study(source, packaged_only)
    if src.kind == "packaged":
        entry = packaged_studies()[src.name]
        return f"<packaged {src.name}.toml>", entry.read_text(encoding="utf-8"), src.name
    assert src.path is not None
    if src.kind == "folder":
        raise FileNotFoundError(f"study file {os.fspath(source)!r} is a directory (a study "
                                f"folder: 'hybridcv sweep run {os.fspath(source)}' resumes it)")
    return str(src.path), read_input_text(src.path), src.path.stem


def read_study_table(source: str | Path, packaged_only: bool = False
                     ) -> tuple[dict[str, Any], str, str]:
    """``(TOML table, display name, default study name)`` of a study file or packaged study
    (only a packaged one with ``packaged_only``)."""
    where, text, stem = resolve_study_path(source, packaged_only)
    try:
        return tomllib.loads(text), where, stem
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where} is not valid TOML: {exc}") from None


def load_study(source: str | Path) -> Study:
    """Load and validate a study TOML file (a path, or the name of a packaged study)."""
    data, where, stem = read_study_table(source)
    return study_from_dict(data, source=where, default_name=stem)


def configure(source: str | Path, *, packaged_only: bool = False,
              output: str | Path | None = None,
              seeds: Iterable[int] | None = None, train: Mapping[str, Any] | None = None,
              hybrid: Mapping[str, Any] | None = None,
              beyond: Mapping[str, Any] | None = None,
              classical: Mapping[str, Any] | None = None,
              protocol: str | None = None) -> Study:
    """A study file or packaged study with settings replaced, validated as a study file is:
    ``protocol`` replaces the file's (and the file's own keys of the settings it fixes),
    ``seeds`` for every group (each size then trains as one ensemble), ``train`` keys,
    ``hybrid`` (``classical``) keys of the hybrid (classical) groups (``cutoffs``, ``a_max``,
    ...), ``beyond`` settings merged in (``None`` values ignored everywhere) and the ``output``
    folder. ``packaged_only``: ``source`` names a packaged study, never a file."""
    data, where, stem = read_study_table(source, packaged_only)
    data = dict(data)
    groups = [dict(g) for g in data.get("group", [])]
    if protocol is not None:
        chosen = load_protocol(protocol)
        data["protocol"] = str(protocol)
        data["train"] = {k: v for k, v in data.get("train", {}).items()
                         if k not in chosen.train_settings()}
        for g in groups:
            for k in chosen.spec_options(str(g.get("kind"))):
                g.pop(k, None)
    if seeds is not None:
        seeds = [int(s) for s in seeds]
        for g in groups:
            g["seeds"], g["chunk_size"] = seeds, max(len(seeds), 1)
    for g in groups:
        settings = hybrid if g.get("kind") == "hybrid" else classical
        g.update({k: v for k, v in (settings or {}).items() if v is not None})
    data["group"] = groups
    data["train"] = {**data.get("train", {}),
                     **{k: v for k, v in (train or {}).items() if v is not None}}
    merged = {**data.get("beyond", {}), **{k: v for k, v in (beyond or {}).items()
                                          if v is not None}}
    if merged:
        data["beyond"] = merged
    if output is not None:
        data["output"] = str(output)
    return study_from_dict(data, source=where, default_name=stem)
