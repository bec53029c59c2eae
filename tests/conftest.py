"""Shared fixtures: the reference data of tests/data and a local x64 switch."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import jax
import pytest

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
    """Enable 64-bit JAX for one test only (hybridcv itself never flips global settings)."""
    yield from _x64_set_to(True)


@pytest.fixture
def no_x64():
    """Run one test with 64-bit JAX disabled, whatever the session default is."""
    yield from _x64_set_to(False)
