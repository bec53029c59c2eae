"""Study specs: a sweep of network sizes x seeds, loaded from TOML and expanded into tasks and runs.

A study file (``configs/paper.toml`` is the paper's study, paper-spec §4 and A8)::

    name = "paper"                  # [A-Za-z0-9_.-]+; default: the file's stem
    description = "..."             # optional, free text
    output = "studies/paper"        # default "studies/<name>"; relative to the working directory
    chunk_size = 10                 # seeds per task (one vmapped ensemble); default 10

    [train]                         # TrainConfig fields, all optional (paper defaults)
    epochs = 200
    batch_size = 32
    learning_rate = 0.001
    l1 = 0.01
    adam_eps = 1e-7

    [[group]]                       # one or more groups; each is a grid modes x layers (x cutoffs)
    kind = "hybrid"                 # "hybrid" or "classical"
    modes = [2, 3]                  # an int or a list of ints >= 1
    layers = [1, 2, 3, 4, 5]
    cutoffs = [5, 8, 11]            # hybrid only (required there); ints >= 2
    seeds = 10                      # n (seeds 0..n-1) or an explicit list of distinct ints >= 0
    chunk_size = 10                 # optional per-group override
    # hybrid spec options: a_max, encoding_order, amplitude_init, legacy_block_scaling, dtype
    # classical spec options: input_activation

Every (kind, modes, layers, cutoff) may appear in one group only. A **task** is one size x a chunk
of at most ``chunk_size`` of its seeds, trained as one vmapped ensemble; a **run** is one network
(one size and one seed), identified by :func:`hybridcv.sweep.store.run_id` of its spec, training
config and seed. Loading validates everything and raises ``ValueError``/``TypeError`` naming the
file, the key and the allowed values.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from hybridcv.models.spec import Spec, make_spec
from hybridcv.sweep.store import run_id
from hybridcv.train.loop import TrainConfig

__all__ = [
    "KINDS",
    "Run",
    "Size",
    "Study",
    "Task",
    "load_study",
    "packaged_studies",
    "resolve_study_path",
    "study_from_dict",
]

KINDS = ("hybrid", "classical")
DEFAULT_CHUNK_SIZE = 10
TOP_KEYS = ("name", "description", "output", "chunk_size", "train", "beyond", "group")
GROUP_KEYS = ("kind", "modes", "layers", "cutoffs", "seeds", "chunk_size")
SPEC_OPTIONS: dict[str, tuple[str, ...]] = {
    "hybrid": ("a_max", "encoding_order", "amplitude_init", "legacy_block_scaling", "dtype"),
    "classical": ("input_activation",),
}
TRAIN_KEYS = tuple(f.name for f in fields(TrainConfig))
_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")


# ---- the frozen study ------------------------------------------------------------------------
@dataclass(frozen=True)
class Size:
    """One network size of a study: kind, modes, layers, cutoff (hybrid) and its seeds."""

    kind: str
    modes: int
    layers: int
    cutoff: int | None
    seeds: tuple[int, ...]
    chunk_size: int = DEFAULT_CHUNK_SIZE
    options: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        """``hybrid-M2-L1-c11`` / ``classical-M2-L1``: unique within a study."""
        base = f"{self.kind}-M{self.modes}-L{self.layers}"
        return base if self.cutoff is None else f"{base}-c{self.cutoff}"

    def spec(self) -> Spec:
        kw = dict(self.options)
        if self.kind == "hybrid":
            kw["cutoff"] = self.cutoff
        return make_spec(self.kind, modes=self.modes, layers=self.layers, **kw)

    @property
    def n_params(self) -> int:
        return self.spec().n_params

    def key(self) -> tuple[str, int, int, int | None]:
        return (self.kind, self.modes, self.layers, self.cutoff)

    def to_dict(self) -> dict[str, Any]:
        """The size as a one-size ``[[group]]`` table (what :func:`study_from_dict` reads)."""
        d: dict[str, Any] = {"kind": self.kind, "modes": [self.modes], "layers": [self.layers]}
        if self.cutoff is not None:
            d["cutoffs"] = [self.cutoff]
        d["seeds"] = list(self.seeds)
        d["chunk_size"] = self.chunk_size
        d.update(dict(self.options))
        return d


@dataclass(frozen=True)
class Run:
    """One network of a study: a size, a seed, its run id and the task that trains it."""

    run_id: str
    size: Size
    seed: int
    task_id: str


@dataclass(frozen=True)
class Task:
    """One size x a chunk of its seeds: the unit executors schedule (one vmapped ensemble)."""

    task_id: str
    size: Size
    seeds: tuple[int, ...]
    run_ids: tuple[str, ...]

    def runs(self) -> list[Run]:
        return [Run(r, self.size, s, self.task_id)
                for r, s in zip(self.run_ids, self.seeds, strict=True)]

    @property
    def cost(self) -> float:
        """Rough relative cost (for balancing shards and ordering Dask tasks), ~ flops per run.

        Hybrid: every gate touches a ``cutoff**modes`` state and costs ``~cutoff`` per element
        (two-mode gates more), repeated per layer; classical nets are a few hundred multiply-adds.
        """
        s = self.size
        if s.kind == "hybrid":
            c = s.cutoff or 1
            per_run = (c ** (s.modes + 1)) * s.modes * (s.layers + 1) * 10.0
        else:
            per_run = float(s.n_params)
        return per_run * len(self.seeds) + 2000.0  # + compilation

    def to_dict(self) -> dict[str, Any]:
        return {"task_id": self.task_id, "size": self.size.label, "seeds": list(self.seeds),
                "run_ids": list(self.run_ids)}


@dataclass(frozen=True)
class Study:
    """A validated study: sizes (with seeds), training settings, output folder, chunk size."""

    name: str
    sizes: tuple[Size, ...]
    train: TrainConfig = field(default_factory=TrainConfig)
    output: Path = Path("studies")
    chunk_size: int = DEFAULT_CHUNK_SIZE
    description: str = ""
    source: str | None = field(default=None, compare=False)
    #: beyond-the-paper settings for every run (``[beyond]``: loss, detector_efficiency, shots,
    #: train_noise_bits); they enter the records' options and run ids
    beyond: tuple[tuple[str, Any], ...] = ()

    def run_options(self, kind: str) -> dict[str, Any] | None:
        """The record options of a run of ``kind`` in this study (None for a plain run)."""
        if not self.beyond:
            return None
        from hybridcv.models.lossy import record_options

        return record_options(kind, **dict(self.beyond)) or None

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(k for k in KINDS if any(s.kind == k for s in self.sizes))

    def grid(self, kind: str) -> tuple[tuple[int, int], ...]:
        """The sorted distinct (modes, layers) pairs of ``kind``."""
        return tuple(sorted({(s.modes, s.layers) for s in self.sizes if s.kind == kind}))

    def cutoffs(self, kind: str, modes: int, layers: int) -> tuple[int, ...]:
        return tuple(sorted(s.cutoff for s in self.sizes if s.key()[:3] == (kind, modes, layers)
                            and s.cutoff is not None))

    def tasks(self) -> list[Task]:
        """Every task, in file order (sizes as listed, then seed chunks in order)."""
        train = self.train.to_dict()
        out = []
        for size in self.sizes:
            spec = size.spec().to_dict()
            for i in range(0, len(size.seeds), size.chunk_size):
                chunk = size.seeds[i:i + size.chunk_size]
                tid = f"{size.label}-s{chunk[0]}" + (f"-{chunk[-1]}" if len(chunk) > 1 else "")
                opts = self.run_options(size.kind)
                out.append(Task(tid, size, chunk,
                                tuple(run_id(spec, train, s, opts) for s in chunk)))
        return out

    def runs(self) -> list[Run]:
        return [r for t in self.tasks() for r in t.runs()]

    @property
    def n_runs(self) -> int:
        return sum(len(s.seeds) for s in self.sizes)

    def n_runs_of(self, kind: str) -> int:
        return sum(len(s.seeds) for s in self.sizes if s.kind == kind)

    def with_output(self, output: str | Path) -> Study:
        return Study(self.name, self.sizes, self.train, Path(output), self.chunk_size,
                     self.description, self.source, self.beyond)

    def with_beyond(self, **settings: Any) -> Study:
        """The same study with beyond-the-paper settings merged in (None values ignored)."""
        merged = dict(self.beyond)
        merged.update({k: v for k, v in settings.items() if v is not None})
        return Study(self.name, self.sizes, self.train, self.output, self.chunk_size,
                     self.description, self.source, _beyond("beyond", merged))

    def to_dict(self) -> dict[str, Any]:
        """The study in the TOML schema (one group per size); ``study_from_dict`` inverts it."""
        return {"name": self.name, "description": self.description, "output": str(self.output),
                "chunk_size": self.chunk_size, "train": self.train.to_dict(),
                **({"beyond": dict(self.beyond)} if self.beyond else {}),
                "group": [s.to_dict() for s in self.sizes]}

    def definition(self) -> dict[str, Any]:
        """What determines the study's runs (no output folder): to compare two studies."""
        d = self.to_dict()
        d.pop("output")
        d.pop("description")
        return d

    def summary(self) -> str:
        lines = [f"study {self.name!r}: {self.n_runs} runs in {len(self.tasks())} tasks "
                 f"({', '.join(f'{self.n_runs_of(k)} {k}' for k in self.kinds)}), "
                 f"{self.train.epochs} epochs, output {str(self.output)!r}"]
        for s in self.sizes:
            lines.append(f"  {s.label:<22} {s.n_params:>4} params  {len(s.seeds):>3} seeds")
        return "\n".join(lines)


# ---- validation ------------------------------------------------------------------------------
def _fail(where: str, msg: str) -> ValueError:
    return ValueError(f"{where}: {msg}")


def _beyond(where: str, d: Any) -> tuple[tuple[str, Any], ...]:
    """Validate the ``[beyond]`` table: loss, detector_efficiency (in (0, 1]), shots (int >= 1),
    train_noise_bits (> 0)."""
    from hybridcv.models.lossy import BEYOND_KEYS, record_options

    if not isinstance(d, Mapping):
        raise _fail(where, f"expected a table, got {d!r}")
    _check_keys(where, d, BEYOND_KEYS)
    try:
        record_options("hybrid", **d)
    except (TypeError, ValueError) as exc:
        raise _fail(where, str(exc)) from exc
    return tuple(sorted(d.items()))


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
        return tuple(range(v))
    if isinstance(v, list):
        return _int_list(where, v, 0)
    raise _fail(where, f"expected a seed count n >= 1 (seeds 0..n-1) or a list of distinct "
                       f"integers >= 0, got {v!r}")


def _chunk(where: str, v: Any) -> int:
    if not (_is_int(v) and v >= 1):
        raise _fail(where, f"expected an integer >= 1 (seeds per task), got {v!r}")
    return v


def _train(where: str, v: Any) -> TrainConfig:
    if not isinstance(v, Mapping):
        raise _fail(where, f"expected a table of {', '.join(TRAIN_KEYS)}, got {v!r}")
    _check_keys(where, v, TRAIN_KEYS)
    kw = dict(v)
    for k in ("learning_rate", "l1", "adam_eps"):
        if k in kw and _is_int(kw[k]):
            kw[k] = float(kw[k])
    for k, x in kw.items():
        want_int = k in ("epochs", "batch_size")
        ok = _is_int(x) if want_int else isinstance(x, float)
        if not ok:
            raise _fail(f"{where}.{k}", f"expected {'an integer' if want_int else 'a number'}, "
                                        f"got {x!r}")
    try:
        return TrainConfig(**kw)
    except (TypeError, ValueError) as exc:
        raise _fail(where, str(exc)) from None


def _group(where: str, g: Any, default_chunk: int) -> list[Size]:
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
    options = tuple(sorted((k, g[k]) for k in SPEC_OPTIONS[kind] if k in g))
    sizes = []
    for m in modes:
        for layer in layers:
            for c in cutoffs:
                s = Size(kind, m, layer, c, seeds, chunk, options)
                try:
                    s.spec()
                except (TypeError, ValueError) as exc:
                    raise _fail(where, str(exc)) from None
                sizes.append(s)
    return sizes


def study_from_dict(d: Mapping[str, Any], source: str | None = None,
                    default_name: str | None = None) -> Study:
    """Validate a study given as a dict in the TOML schema (see the module docstring)."""
    where = source or "study"
    if not isinstance(d, Mapping):
        raise TypeError(f"{where}: a study is a table, got {type(d).__name__}")
    _check_keys(where, d, TOP_KEYS)
    name = d.get("name", default_name)
    if not (isinstance(name, str) and _NAME_RE.match(name)):
        raise _fail(f"{where}: name", f"expected letters, digits, '_', '.', '-', got {name!r}")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise _fail(f"{where}: description", f"expected a string, got {description!r}")
    output = d.get("output", f"studies/{name}")
    if not (isinstance(output, str) and output.strip()):
        raise _fail(f"{where}: output", f"expected a folder path, got {output!r}")
    chunk = _chunk(f"{where}: chunk_size", d.get("chunk_size", DEFAULT_CHUNK_SIZE))
    train = _train(f"{where}: train", d.get("train", {}))
    groups = d.get("group")
    if not (isinstance(groups, list) and groups):
        raise _fail(where, "needs at least one [[group]] table (kind, modes, layers, seeds)")
    sizes: list[Size] = []
    seen: dict[tuple, int] = {}
    for i, g in enumerate(groups):
        for s in _group(f"{where}: group[{i}]", g, chunk):
            if s.key() in seen:
                raise _fail(f"{where}: group[{i}]", f"size {s.label} already comes from "
                                                    f"group[{seen[s.key()]}]")
            seen[s.key()] = i
            sizes.append(s)
    beyond = _beyond(f"{where}: beyond", d.get("beyond", {}))
    return Study(name, tuple(sizes), train, Path(output), chunk, description, source, beyond)


# ---- files and packaged studies --------------------------------------------------------------
def packaged_studies() -> dict[str, Any]:
    """Study files shipped with hybridcv (``hybridcv/configs/*.toml``), by name."""
    folder = resources.files("hybridcv") / "configs"
    try:
        entries = list(folder.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    return {e.name[:-5]: e for e in entries if e.name.endswith(".toml")}


def resolve_study_path(source: str | Path) -> tuple[str, str, str]:
    """``(display name, TOML text, default study name)`` of a file path or a packaged name.

    A path that exists wins; otherwise ``paper``/``paper.toml`` names a packaged study.
    """
    p = Path(source)
    if p.is_file():
        return str(p), p.read_text(encoding="utf-8"), p.stem
    if p.is_dir():
        raise FileNotFoundError(f"study file {str(source)!r} is a directory")
    packaged = packaged_studies()
    name = str(source)[:-5] if str(source).endswith(".toml") else str(source)
    if "/" not in name and name in packaged:
        return f"<packaged {name}.toml>", packaged[name].read_text(encoding="utf-8"), name
    names = ", ".join(sorted(packaged)) or "none"
    raise FileNotFoundError(f"study file {str(source)!r} not found (packaged studies: {names})")


def load_study(source: str | Path) -> Study:
    """Load and validate a study TOML file (a path, or the name of a packaged study)."""
    where, text, stem = resolve_study_path(source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where} is not valid TOML: {exc}") from None
    return study_from_dict(data, source=where, default_name=stem)
