"""Shared fixtures: the reference data of tests/data, a local x64 switch, an isolated cache, the
fake training driver (the fakes themselves live in tests/fakes.py)."""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

# XLA's CPU compiler at its fastest setting: the suite is compile-bound (hundreds of small
# programs, each run a few times), so LLVM's expensive optimisations cost more than they save.
# The results are the same IEEE arithmetic (no fast-math either way); only the generated code's
# speed differs. Measured on tests/fock + tests/circuits with two workers, 2026-12-21: 4 min 40 s
# with XLA's defaults, 3 min 51 s with these. HYBRIDCV_TEST_XLA_DEFAULTS=1 runs the suite with
# XLA's defaults. Set before JAX starts its CPU backend (it reads XLA_FLAGS then), here in the
# controller and inherited by the pytest-xdist workers.
if not os.environ.get("HYBRIDCV_TEST_XLA_DEFAULTS"):
    _FAST_COMPILE = "--xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true"
    if _FAST_COMPILE not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_FAST_COMPILE}".strip()

import jax  # noqa: E402
import pytest  # noqa: E402

DATA = Path(__file__).resolve().parent / "data"


def data_file(name: str) -> Path:
    """A file of ``tests/data``; a missing one fails the test (the data ship with the tests)."""
    path = DATA / name
    if not path.exists():
        pytest.fail(f"test data {path} is missing (tests/data is part of the repository)")
    return path


def load_reference(name: str) -> dict:
    """A reference file of ``tests/data`` (``NAME.json.gz``), decompressed and parsed."""
    with gzip.open(data_file(name + ".gz"), "rt", encoding="utf-8") as f:
        return json.load(f)


def _golden() -> dict:
    with open(data_file("golden_metrics.json"), encoding="utf-8") as f:
        return json.load(f)["runs"]


def assert_golden(records: list[dict], expect: int | None = None) -> int:
    """Every record whose run id is in ``tests/data/golden_metrics.json`` (runs trained before the
    redesign of issue 12) has the golden per-epoch metrics and final parameters; returns how many
    were checked (``expect``: how many must be)."""
    import numpy as np

    golden = _golden()
    checked = 0
    for rec in records:
        want = golden.get(rec["run_id"])
        if want is None:
            continue
        assert rec["spec"] == want["spec"] and rec["seed"] == want["seed"]
        assert rec.get("options", {}) == want["options"] and rec["a_max"] == want["a_max"]
        for key, values in want["metrics"].items():
            np.testing.assert_allclose(rec["metrics"][key], values, rtol=1e-5, atol=1e-6,
                                       err_msg=f"{rec['run_id']} {key}")
        got = jax.tree_util.tree_leaves(rec["params"])
        ref = jax.tree_util.tree_leaves(want["params"])
        assert len(got) == len(ref)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6, err_msg=rec["run_id"])
        checked += 1
    if expect is not None:
        assert checked == expect, f"{checked} of the records are golden runs, expected {expect}"
    return checked


@pytest.fixture(scope="session")
def pure_cases() -> list[dict]:
    return load_reference("sf_fock_cases.json")["cases"]


@pytest.fixture(scope="session")
def loss_cases() -> list[dict]:
    return load_reference("sf_fock_loss_cases.json")["cases"]


def _x64_set_to(value: bool):
    old = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", value)
    yield
    jax.config.update("jax_enable_x64", old)


@pytest.fixture
def x64():
    """Enable 64-bit JAX for one test only, with the package's one switch
    (:func:`hybridcv.fock.x64_for`; hybridcv itself never flips global settings on import)."""
    from hybridcv.fock.conventions import x64_for

    with x64_for("complex128"):
        yield


@pytest.fixture
def no_x64():
    """Run one test with 64-bit JAX disabled, whatever the session default is."""
    yield from _x64_set_to(False)


@pytest.fixture
def isolated_cache(tmp_path, monkeypatch):
    """A fresh hybridcv cache directory (a_max searches, compiled programs) for one test."""
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture
def fake_training(monkeypatch):
    """The training driver replaced by :func:`fakes.fake_train_run` (records with the right ids,
    accuracy 0.5 + seed / 100, every epoch reported with numpy metrics); the list of
    ``(kind, seeds)`` of every call."""
    from fakes import patch_training

    return patch_training(monkeypatch, metrics=True)


#: the files that take longest (``--durations``, 2026-12-21), scheduled first: pytest-xdist's
#: ``--dist loadfile`` hands files to the workers in collection order, and one of these last
#: would keep one worker busy for a minute after the other has finished
HEAVY_FIRST = (
    "tests/test_docs.py", "tests/fock/test_native.py", "tests/sweep/test_executors.py",
    "tests/train/test_training.py", "tests/circuits/test_program.py",
    "tests/train/test_step.py", "tests/test_nothing_silently_wrong.py",
    "tests/fock/test_reference_pure.py", "tests/fock/test_reference_loss.py",
    "tests/noise/test_curves.py", "tests/train/test_golden.py",
    "tests/circuits/test_autodiff.py", "tests/models/test_param_shift.py",
    "tests/circuits/test_templates.py", "tests/cli/test_beyond_cli.py",
)


def pytest_collection_modifyitems(session, config, items):
    """Run :data:`HEAVY_FIRST` before the other files (a stable sort: the order within a file,
    and of the other files, is unchanged)."""
    root = Path(__file__).resolve().parent.parent
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}

    def key(item):
        try:
            rel = Path(str(item.fspath)).resolve().relative_to(root).as_posix()
        except ValueError:
            return len(rank)
        return rank.get(rel, len(rank))

    items.sort(key=key)
