"""Shared fixtures: reference data from ../shared/reference and a local x64 switch."""

from __future__ import annotations

import json
import os
from pathlib import Path

import jax
import pytest

_CANDIDATES = [
    os.environ.get("HYBRIDCV_REFERENCE_DIR", ""),
    str(Path(__file__).resolve().parents[1] / ".." / "shared" / "reference"),
    "/work/shared/reference",
]


def reference_dir() -> Path:
    for c in _CANDIDATES:
        if c and (Path(c) / "sf_fock_cases.json").exists():
            return Path(c)
    pytest.skip("shared/reference not found (set HYBRIDCV_REFERENCE_DIR)")


def load_reference(name: str) -> dict:
    with open(reference_dir() / name) as f:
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
