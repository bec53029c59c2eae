"""``hybridcv simulate``: output equals ``fock.simulate``; bad input exits 2 with one line."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hybridcv
from hybridcv.cli import simulate_cmd
from hybridcv.cli.app import COMMANDS, build_parser, main
from hybridcv.fock import simulate

MOMENTS = ("quad_x", "quad_p", "mean_photon", "quad_x_var", "quad_p_var", "photon_var")

OPS = [
    {"gate": "Dgate", "params": [0.5, 0.3], "modes": [0]},
    {"gate": "Sgate", "params": [-0.2, 0.1], "modes": [1]},
    {"gate": "BSgate", "params": [0.7, -0.4], "modes": [1, 0]},
    {"gate": "Kgate", "params": [0.1], "modes": [0]},
]


def _run(capsys, argv: list[str]) -> tuple[int, str, str]:
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _assert_matches(out: dict, res, exact: bool = True) -> None:
    if exact:
        assert out["norm"] == res.norm
    else:
        assert out["norm"] == pytest.approx(res.norm, rel=1e-12)
    for name in MOMENTS:
        got, ref = np.array(out[name]), np.asarray(getattr(res, name), dtype=np.float64)
        if exact:  # float32 -> JSON -> float64 round-trips exactly
            np.testing.assert_array_equal(got, ref, err_msg=name)
        else:
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14, err_msg=name)


def _write(tmp_path, data, name="circuit.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return str(path)


# ---------------------------------------------------------------- success


def test_example_matches_library(capsys):
    rc, out, err = _run(capsys, ["simulate", "example"])
    assert rc == 0 and err == ""
    data = json.loads(out)
    example = json.loads(simulate_cmd.example_text())
    assert example["n_modes"] == 2 and example["cutoff"] == 11
    assert [op["gate"] for op in example["ops"]] == ["HybridEncoding", "CVNeuralNetLayer"]
    res = simulate(example["ops"], 2, 11)
    assert (data["n_modes"], data["cutoff"], data["dtype"]) == (2, 11, "complex64")
    _assert_matches(data, res)
    assert data["is_mixed"] is False
    assert 0.9999 < data["norm"] <= 1.0 + 1e-6  # cutoff 11 is ample for this circuit
    assert "ket_real" not in data


def test_list_file_with_flags_and_ket(capsys, tmp_path):
    path = _write(tmp_path, OPS)
    rc, out, _ = _run(capsys, ["simulate", path, "--modes", "2", "--cutoff", "6", "--ket"])
    assert rc == 0
    data = json.loads(out)
    res = simulate(OPS, 2, 6)
    _assert_matches(data, res)
    assert data["ket_shape"] == [6, 6]
    ket = np.reshape(np.array(data["ket_real"]) + 1j * np.array(data["ket_imag"]), (6, 6))
    np.testing.assert_array_equal(ket, res.ket)
    assert abs(ket[1, 0]) > 0.1  # a non-trivial state


def test_object_file_defaults_and_overrides(capsys, tmp_path):
    path = _write(tmp_path, {"n_modes": 2, "cutoff": 5, "description": "x", "ops": OPS})
    rc, out, _ = _run(capsys, ["simulate", path])
    assert rc == 0
    _assert_matches(json.loads(out), simulate(OPS, 2, 5))
    # flags win over the file's values
    rc, out, _ = _run(capsys, ["simulate", path, "-c", "8", "-m", "3"])
    assert rc == 0
    data = json.loads(out)
    assert (data["n_modes"], data["cutoff"]) == (3, 8) and len(data["quad_x"]) == 3
    _assert_matches(data, simulate(OPS, 3, 8))


def test_complex128_enables_x64_only_for_the_command(capsys, tmp_path, no_x64):
    path = _write(tmp_path, OPS)
    rc, out, _ = _run(capsys, ["simulate", path, "-m", "2", "-c", "7", "--dtype", "complex128"])
    assert rc == 0
    assert not jax.config.jax_enable_x64  # restored afterwards
    data = json.loads(out)
    assert data["dtype"] == "complex128"
    jax.config.update("jax_enable_x64", True)  # undone by the no_x64 fixture
    res = simulate(OPS, 2, 7, dtype=jnp.complex128)
    _assert_matches(data, res, exact=False)
    single = simulate(OPS, 2, 7)
    assert abs(data["norm"] - single.norm) < 1e-6  # same physics as complex64 ...
    assert data["norm"] != float(np.float32(data["norm"]))  # ... but not a float32 value


def test_dtype_from_file_and_output_file(capsys, tmp_path, no_x64):
    path = _write(tmp_path, {"n_modes": 1, "cutoff": 4, "dtype": "complex128", "ops": OPS[:1]})
    dest = tmp_path / "out.json"
    rc, out, _ = _run(capsys, ["simulate", path, "--output", str(dest)])
    assert rc == 0 and out == ""
    data = json.loads(dest.read_text())
    assert data["dtype"] == "complex128"
    # coherent state |alpha>, alpha = 0.5 e^{0.3 i}, at cutoff 4: <n> = sum_n n P(n)
    alpha2 = 0.25
    p = np.exp(-alpha2) * alpha2 ** np.arange(4) / np.array([1, 1, 2, 6])
    assert data["mean_photon"][0] == pytest.approx(float(p @ np.arange(4)), abs=1e-14)
    assert data["norm"] == pytest.approx(float(p.sum()), abs=1e-14)


def test_stdin(capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO(json.dumps({"ops": OPS[:2]})))
    rc, out, _ = _run(capsys, ["simulate", "-", "-m", "2", "-c", "5"])
    assert rc == 0
    _assert_matches(json.loads(out), simulate(OPS[:2], 2, 5))


# ---------------------------------------------------------------- errors


def _assert_one_line_error(rc: int, out: str, err: str, *fragments: str) -> None:
    assert rc == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hybridcv: error: "), err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in lines[0], (frag, lines[0])


def test_missing_file(capsys, tmp_path):
    missing = str(tmp_path / "nope.json")
    _assert_one_line_error(*_run(capsys, ["simulate", missing, "-m", "1", "-c", "4"]), missing)


def test_directory_instead_of_file(capsys, tmp_path):
    _assert_one_line_error(*_run(capsys, ["simulate", str(tmp_path)]), str(tmp_path), "directory")


def test_invalid_json(capsys, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('[{"gate": "Dgate", ')
    _assert_one_line_error(*_run(capsys, ["simulate", str(path), "-m", "1", "-c", "4"]),
                           str(path), "not valid JSON")


@pytest.mark.parametrize(
    "argv_tail, data, fragments",
    [
        (["-m", "1", "-c", "0"], OPS[:1], ["cutoff", "0"]),
        (["-m", "1", "-c", "-3"], OPS[:1], ["cutoff", "-3"]),
        (["-m", "0", "-c", "4"], OPS[:1], ["n_modes", "0"]),
        ([], {"n_modes": 1, "cutoff": "5", "ops": OPS[:1]}, ["cutoff", "'5'"]),
        ([], {"n_modes": 1, "cutoff": 2.5, "ops": OPS[:1]}, ["cutoff", "2.5"]),
        (["-m", "1", "-c", "4"], [{"gate": "Xgate", "params": [1.0], "modes": [0]}],
         ["unknown gate", "'Xgate'"]),
        (["-m", "1", "-c", "4"], [{"gate": "Dgate", "params": [0.1, 0.0], "modes": [1]}],
         ["mode 1", "0..0"]),
        (["-c", "4"], OPS[:1], ["--modes", "n_modes"]),
        (["-m", "1"], {"n_modes": 1, "ops": OPS[:1]}, ["--cutoff", "cutoff"]),
        (["-m", "1", "-c", "4"], {"gates": OPS[:1]}, ["ops", "gates"]),
        (["-m", "1", "-c", "4"], 3.5, ["float"]),
        ([], {"n_modes": 1, "cutoff": 4, "dtype": "float32", "ops": OPS[:1]}, ["'float32'"]),
    ],
)
def test_bad_input_exit_2_one_line(capsys, tmp_path, argv_tail, data, fragments):
    path = _write(tmp_path, data)
    _assert_one_line_error(*_run(capsys, ["simulate", path, *argv_tail]), *fragments)


@pytest.mark.parametrize(
    "argv",
    [[], ["frobnicate"], ["simulate"], ["simulate", "example", "--cutoff", "abc"],
     ["simulate", "example", "--dtype", "float32"]],
)
def test_usage_errors_exit_2(capsys, argv):
    rc, out, err = _run(capsys, argv)
    assert rc == 2 and out == ""
    assert "usage: hybridcv" in err and "error:" in err and "Traceback" not in err


def test_version_and_help(capsys):
    rc, out, _ = _run(capsys, ["--version"])
    assert rc == 0 and out.splitlines()[0] == f"hybridcv {hybridcv.__version__}"
    assert out.splitlines()[1].startswith("kernel: ")  # and the Fock kernel a run would use
    rc, out, _ = _run(capsys, ["--help"])
    assert rc == 0 and "simulate" in out
    rc, out, _ = _run(capsys, ["simulate", "--help"])
    assert rc == 0
    for word in ("Dgate", "BSgate", "HybridEncoding", "CVNeuralNetLayer", "example", "--ket"):
        assert word in out


def test_every_command_registers_run():
    parser = build_parser()
    assert "simulate_cmd" in COMMANDS
    args = parser.parse_args(["simulate", "example"])
    assert args.func is simulate_cmd.run


# ---------------------------------------------------------------- subprocesses


def test_python_dash_m(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "hybridcv", "simulate", "example", "--modes", "2", "--cutoff", "11"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["norm"] == pytest.approx(1.0, abs=1e-5)
    assert len(data["quad_x"]) == 2 and data["quad_x"][0] > 0.5


def test_import_is_light(tmp_path):
    code = (
        "import importlib, sys\n"
        "m = importlib.import_module('hybridcv.cli.app')  # the package re-exports main()\n"
        "m.build_parser()\n"
        "heavy = [x for x in ('matplotlib', 'dask', 'pandas', 'sklearn') if x in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
