"""Fuzz tests (hypothesis) of the CLI's contract, issue 13: every generated input -- an op list
for ``simulate``, a study TOML for ``sweep run --dry-run``, flags for ``train`` -- either
succeeds with finite, strict-JSON output or exits 2 with one line on stderr; never a traceback,
an abort or a partly written output.

The default run keeps each property to a few dozen examples (seconds); the ``slow`` marker
runs the same properties with many more (``python -m pytest -m slow tests/test_fuzz.py``).
Training is replaced by a stand-in (the subject is validation, not training).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings  # hypothesis is in the test extra
from hypothesis import strategies as st

from fakes import fake_train_run
from hybridcv.cli.app import main

FAST = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))
SLOW = settings(max_examples=400, deadline=None, database=None,
                suppress_health_check=list(HealthCheck))


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` with stdout and stderr captured; an exception escaping ``main`` (what a
    user would see as a traceback) fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def strict_json(text: str) -> object:
    def refuse(const: str) -> None:
        raise AssertionError(f"bare {const} in the output")

    return json.loads(text, parse_constant=refuse)


def assert_finite(obj: object) -> None:
    if isinstance(obj, dict):
        for v in obj.values():
            assert_finite(v)
    elif isinstance(obj, list):
        for v in obj:
            assert_finite(v)
    elif isinstance(obj, float):
        assert math.isfinite(obj)


def assert_one_line_error(code: int, err: str) -> None:
    """Exit 2 with one ``hybridcv: error:`` line (or argparse's usage block ending in one
    ``hybridcv CMD: error:`` line, for a flag that does not parse)."""
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if lines and lines[0].startswith("usage: "):
        assert lines[-1].startswith("hybridcv ") and ": error: " in lines[-1], err
        return
    assert len(lines) == 1 and lines[0].startswith("hybridcv: error: "), err


# ---- simulate: op lists --------------------------------------------------------------------
numbers = st.one_of(st.floats(-3, 3), st.floats(allow_nan=False, allow_infinity=False),
                    st.integers(-5, 5), st.just(1e30), st.just("x"), st.none())
one_mode = st.sampled_from(["Dgate", "Sgate", "Rgate", "Kgate"])
op = st.one_of(
    st.builds(lambda g, p, m: {"gate": g, "params": p, "modes": m}, one_mode,
              st.lists(numbers, min_size=0, max_size=3), st.lists(st.integers(-1, 3), max_size=2)),
    st.builds(lambda p, m: {"gate": "BSgate", "params": p, "modes": m},
              st.lists(numbers, min_size=2, max_size=2),
              st.lists(st.integers(-1, 3), min_size=1, max_size=3)),
    st.builds(lambda t, m: {"gate": "LossChannel", "params": [t], "modes": m},
              st.floats(-0.5, 1.5), st.lists(st.integers(0, 2), min_size=1, max_size=1)),
    st.fixed_dictionaries({"gate": st.text(max_size=8)}),
)
circuits = st.tuples(st.lists(op, max_size=5), st.integers(0, 3), st.integers(0, 7))


def check_simulate(case: tuple) -> None:
    ops, modes, cutoff = case
    with tempfile.TemporaryDirectory() as tmp:
        src, dest = Path(tmp) / "c.json", Path(tmp) / "out" / "r.json"
        src.write_text(json.dumps(ops))
        dest.parent.mkdir()
        code, _, err = run_cli(["simulate", str(src), "--modes", str(modes), "--cutoff",
                                str(cutoff), "-o", str(dest)])
        if code == 0:
            result = strict_json(dest.read_text())
            assert_finite(result)
            assert result["n_modes"] == modes and result["cutoff"] == cutoff
        else:
            assert_one_line_error(code, err)
            assert not dest.exists()


@FAST
@given(circuits)
def test_fuzz_simulate(case):
    check_simulate(case)


@pytest.mark.slow
@SLOW
@given(circuits)
def test_fuzz_simulate_long(case):
    check_simulate(case)


# ---- sweep run --dry-run: study TOMLs -----------------------------------------------------------
def toml_value(v: object) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


group = st.fixed_dictionaries(
    {"kind": st.sampled_from(["hybrid", "classical", "quantum"])},
    optional={"modes": st.lists(st.integers(-1, 40), min_size=1, max_size=2),
              "layers": st.lists(st.integers(0, 300), min_size=1, max_size=2),
              "cutoffs": st.lists(st.integers(0, 60), min_size=1, max_size=2),
              "seeds": st.one_of(st.integers(-1, 3), st.lists(st.integers(-1, 5), max_size=3)),
              "a_max": st.floats(-1, 1e3, allow_nan=False)})
train = st.fixed_dictionaries({}, optional={
    "epochs": st.integers(-1, 3), "batch_size": st.integers(-1, 10**6),
    "learning_rate": st.floats(-1, 1e7, allow_nan=False), "l1": st.floats(-1, 1),
    "gradient": st.sampled_from(["autodiff", "parameter_shift", "magic"])})
studies = st.tuples(st.lists(group, max_size=3), train, st.integers(-1, 20))


def study_text(groups: list[dict], train_table: dict, chunk: int) -> str:
    lines = [f"name = \"fuzz\"\nchunk_size = {chunk}\n[train]"]
    lines += [f"{k} = {toml_value(v)}" for k, v in train_table.items()]
    for g in groups:
        lines.append("[[group]]")
        lines += [f"{k} = {toml_value(v)}" for k, v in g.items()]
    return "\n".join(lines) + "\n"


def check_study(case: tuple) -> None:
    groups, train_table, chunk = case
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "s.toml", Path(tmp) / "study"
        path.write_text(study_text(groups, train_table, chunk))
        code, stdout, err = run_cli(["sweep", "run", str(path), "--output", str(out),
                                     "--dry-run"])
        if code == 0:
            assert "runs to train with the local executor" in stdout
        else:
            assert_one_line_error(code, err)
        assert not out.exists()  # a dry run writes nothing


@FAST
@given(studies)
def test_fuzz_study_files(case):
    check_study(case)


@pytest.mark.slow
@SLOW
@given(studies)
def test_fuzz_study_files_long(case):
    check_study(case)


# ---- train: flags ----------------------------------------------------------------------------
def fake_train(run, seeds, data=None, progress=None):
    return fake_train_run(run, seeds, a_max=0.1)


flag_values = {
    "--kind": st.sampled_from(["hybrid", "classical", "other"]),
    "--modes": st.integers(-1, 40), "--layers": st.integers(-1, 200),
    "--cutoff": st.integers(-1, 200), "--a-max": st.floats(-1, 1e6, allow_nan=False),
    "--seeds": st.integers(-1, 3), "--epochs": st.integers(-1, 2),
    "--lr": st.floats(-1, 1e7, allow_nan=False), "--batch-size": st.integers(-1, 10**5),
    "--loss": st.floats(-0.5, 1.5), "--shots": st.integers(-1, 5),
    "--train-noise-bits": st.floats(-1, 20, allow_nan=False),
}
flags = st.dictionaries(st.sampled_from(sorted(flag_values)), st.none(), max_size=6).flatmap(
    lambda keys: st.fixed_dictionaries({k: flag_values[k] for k in keys}))


def check_train(chosen: dict) -> None:
    argv = ["train", "--quiet", "--no-figures"]
    argv += [f"{k}={v}" for k, v in chosen.items()]  # "--a-max=-1" is a value, not a flag
    with tempfile.TemporaryDirectory() as tmp, pytest.MonkeyPatch.context() as mp:
        import hybridcv.train.driver as driver

        mp.setattr(driver, "train_run", fake_train)
        mp.setenv("HYBRIDCV_MEMORY_LIMIT", "8G")
        out = Path(tmp) / "run"
        code, _, err = run_cli([*argv, "--out", str(out)])
        if code == 0:
            files = sorted((out / "runs").glob("*.json"))
            assert files
            for f in files:
                assert_finite(strict_json(f.read_text()))
        else:
            assert_one_line_error(code, err)
            assert not out.exists()


@FAST
@given(flags)
def test_fuzz_train_flags(chosen):
    check_train(chosen)


@pytest.mark.slow
@SLOW
@given(flags)
def test_fuzz_train_flags_long(chosen):
    check_train(chosen)
