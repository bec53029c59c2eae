"""Export to Strawberry Fields Blackbird / PennyLane arrays and back (hybridcv.export)."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.cli.app import main
from hybridcv.data import load_dataset
from hybridcv.export import (
    FreeParameter,
    export_record,
    load_exported,
    network_ops,
    ops_to_reference,
    parse_blackbird,
    pennylane_arrays,
    pennylane_shapes,
    to_blackbird,
)
from hybridcv.export.bundle import ExportedNetwork
from hybridcv.fock import simulate
from hybridcv.fock.circuit import cv_layer_ops, hybrid_encoding_ops
from hybridcv.models.hybrid import CV_NAMES, cv_shapes, encode, hybrid_forward
from hybridcv.models.spec import HybridSpec
from hybridcv.records import record_run_id, tree_from_lists, tree_to_lists, write_record

A_MAX = 0.3


def _record(spec: HybridSpec, seed: int = 0) -> dict:
    """A run record as train_run writes it, with random parameters (numpy: no compiling)."""
    rng = np.random.default_rng(seed)
    m = spec.modes
    params = {"dense_in": {"kernel": rng.uniform(-1, 1, (8, 5 * m)),
                           "bias": rng.uniform(-1, 1, 5 * m)},
              "cv": {n: rng.uniform(0, A_MAX if n in ("r", "a") else 2 * np.pi, s)
                     for n, s in cv_shapes(m, spec.layers).items()},
              "dense_out": {"kernel": rng.uniform(-1, 1, (m, 4)), "bias": rng.uniform(-1, 1, 4)}}
    dt = np.float64 if spec.dtype == "complex128" else np.float32
    params = jax.tree_util.tree_map(lambda a: np.asarray(a, dt), params)
    rec = {"spec": spec.to_dict(), "a_max": A_MAX, "params": tree_to_lists(params),
           "seed": seed, "train_config": {"epochs": 1}, "options": {},
           "metrics": {"val_acc": [0.25]}}
    return {**rec, "run_id": record_run_id(rec)}  # a record's file is named by its run id


@pytest.mark.parametrize("layers,modes", [(1, 1), (1, 2), (5, 3), (2, 4)])
def test_pennylane_shapes_formula(layers, modes):
    k = modes * (modes - 1) // 2
    expected = [(layers, k), (layers, k), (layers, modes), (layers, modes), (layers, modes),
                (layers, k), (layers, k), (layers, modes), (layers, modes), (layers, modes),
                (layers, modes)]  # CVNeuralNetLayers.shape: [(L,K)]*2+[(L,M)]*3+[(L,K)]*2+[(L,M)]*4
    assert pennylane_shapes(layers, modes) == expected
    cv = {n: np.zeros(s) for n, s in cv_shapes(modes, layers).items()}
    arrays = pennylane_arrays(cv, layers, modes)
    assert list(arrays) == list(CV_NAMES) == ["theta_1", "phi_1", "varphi_1", "r", "phi_r",
                                              "theta_2", "phi_2", "varphi_2", "a", "phi_a", "k"]
    assert [a.shape for a in arrays.values()] == expected
    with pytest.raises(ValueError, match=r"'theta_1' has shape \(1, 7\)"):
        pennylane_arrays({**arrays, "theta_1": np.zeros((1, 7))}, layers, modes)


def test_blackbird_parses_back_to_the_op_list_and_simulates(x64):
    spec = HybridSpec(2, 2, cutoff=5, a_max=A_MAX, dtype="complex128")
    params = tree_from_lists(_record(spec, 4)["params"], np.float64)
    x = jnp.asarray(load_dataset().x_val[7:8], jnp.float64)
    enc, xq = jax.jit(lambda p: (encode(spec, p, x, A_MAX)[0],
                                 hybrid_forward(spec, p, x, A_MAX).xq[0]))(params)
    enc, xq = np.asarray(enc), np.asarray(xq)
    text = to_blackbird(spec, params["cv"], A_MAX, enc, name="net")
    assert "target fock (cutoff_dim=5)" in text and "BSgate(" in text and "| [0, 1]" in text
    prog = parse_blackbird(text)
    assert (prog.name, prog.version, prog.target, prog.target_options) == (
        "net", "1.0", "fock", {"cutoff_dim": 5})
    assert prog.measurements == [] and prog.free_parameters == []
    # the expansion of hybridcv.fock.circuit, built here independently of the exporter
    p_enc = {"r": enc[:, 0], "phi_r": enc[:, 1], "a": enc[:, 2], "phi_a": enc[:, 3],
             "kappa": enc[:, 4]}
    expected = hybrid_encoding_ops(p_enc, (0, 1), order="SDK")
    for layer in range(spec.layers):
        expected += cv_layer_ops({n: params["cv"][n][layer] for n in CV_NAMES}, (0, 1))
    assert len(prog.ops) == len(expected) == 6 + 2 * 12
    for got, want in zip(prog.ops, expected, strict=True):
        assert got["gate"] == want.gate and got["modes"] == list(want.modes)
        assert got["params"] == [float(v) for v in want.params]  # repr(float): exact
    res = simulate(prog.ops, 2, 5, dtype=jnp.complex128)
    np.testing.assert_allclose(res.quad_x, xq, rtol=0, atol=1e-12)
    # the template: free parameters bound to the same values give the same program
    tmpl = parse_blackbird(to_blackbird(spec, params["cv"], A_MAX, None, measure=True))
    names = [f"enc{m}_{k}" for m in range(2) for k in ("r", "phi_r", "a", "phi_a", "kappa")]
    assert sorted(tmpl.free_parameters) == sorted(names)
    assert tmpl.ops[0] == {"gate": "Sgate", "params": [FreeParameter("enc0_r"),
                                                       FreeParameter("enc0_phi_r")], "modes": [0]}
    assert tmpl.measurements == [("MeasureHomodyne", {"phi": 0.0}, [0]),
                                 ("MeasureHomodyne", {"phi": 0.0}, [1])]
    values = {f"enc{m}_{k}": float(enc[m, i]) for m in range(2)
              for i, k in enumerate(("r", "phi_r", "a", "phi_a", "kappa"))}
    assert tmpl.bind(values) == prog.ops == ops_to_reference(network_ops(spec, params["cv"], enc))
    with pytest.raises(KeyError, match="enc1_kappa"):
        tmpl.bind({k: v for k, v in values.items() if k != "enc1_kappa"})


@pytest.mark.parametrize("fmt", ["blackbird", "pennylane"])
def test_export_import_round_trips_predictions_exactly(tmp_path, fmt):
    spec = HybridSpec(2, 1, cutoff=5, a_max=A_MAX)
    rec = _record(spec, 1)
    files = export_record(rec, fmt, tmp_path / fmt, sample=3)
    names = {f.name for f in files}
    assert {"manifest.json", "classical.npz", "README.txt"} <= names
    assert ({"circuit.xbb", "circuit_sample3.xbb"} if fmt == "blackbird"
            else {"cv_layers.npz", "encoding_sample3.npz"}) <= names
    net = load_exported(tmp_path / fmt)
    assert net.spec == spec and net.a_max == A_MAX
    original = tree_from_lists(rec["params"])
    for a, b in zip(jax.tree_util.tree_leaves(original), jax.tree_util.tree_leaves(net.params),
                    strict=True):
        assert a.dtype == b.dtype == np.float32 and np.array_equal(a, b)
    x = load_dataset().x_val[:64]
    reference = ExportedNetwork(spec, original, A_MAX, {}, tmp_path)  # the record's network
    assert np.array_equal(reference.predict(x), net.predict(x))  # models.network.forward
    m = net.manifest
    assert m["run_id"] == rec["run_id"] and m["encoding"]["order"] == "SDK"
    assert m["encoding"]["scale"] == pytest.approx([A_MAX, 2 * np.pi, A_MAX, 2 * np.pi,
                                                    2 * np.pi] * 2)
    stored = np.asarray(m["sample"]["probs"], np.float32)
    assert np.array_equal(net.predict(x[3:4])[0], stored)
    if fmt == "pennylane":
        with np.load(tmp_path / fmt / "encoding_sample3.npz") as z:
            np.testing.assert_array_equal(np.stack([z[k] for k in ("r", "phi_r", "a", "phi_a",
                                                                   "kappa")], -1),
                                          np.asarray(m["sample"]["encoding"], np.float32))
        assert m["pennylane"]["shapes"] == [list(s) for s in pennylane_shapes(1, 2)]


def test_cli_export_and_import(tmp_path, capsys):
    spec = HybridSpec(2, 1, cutoff=4, a_max=A_MAX)
    study = tmp_path / "study"
    for seed in (0, 1):
        write_record(study, _record(spec, seed))
    out = tmp_path / "bb"
    assert main(["export", str(study), "--format", "blackbird", "--seed", "1", "--sample", "2",
                 "--out", str(out)]) == 0
    assert f"exported run {_record(spec, 1)['run_id']} (seed 1)" in capsys.readouterr().out
    assert main(["import", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sample"] == {"index": 2, "split": "val", "probs_match": True,
                                 "max_abs_diff": 0.0}
    assert summary["format"] == "blackbird" and 0.0 <= summary["val_acc"] <= 1.0
    # bad input: exit code 2 and a message naming the problem
    assert main(["export", str(study), "--format", "pennylane", "--out", str(tmp_path / "x")]) == 2
    assert "2 hybrid runs" in capsys.readouterr().err
    assert main(["export", str(study), "--format", "pennylane", "--seed", "0", "--sample", "300",
                 "--out", str(tmp_path / "y")]) == 2
    assert "samples 0..299" in capsys.readouterr().err


def test_parser_errors_name_the_line():
    head = "name p\nversion 1.0\ntarget fock (cutoff_dim=4)\n"
    with pytest.raises(ValueError, match=r"line 4: gate 'Vgate' is outside"):
        parse_blackbird(head + "Vgate(0.1) | 0\n")
    with pytest.raises(ValueError, match=r"line 4: unsupported argument 'sqrt\(2\)'"):
        parse_blackbird(head + "Dgate(sqrt(2), 0.0) | 0\n")
    with pytest.raises(ValueError, match=r"line 4: BSgate takes 2 positional parameter\(s\) "
                                         r"on 2 mode\(s\)"):
        parse_blackbird(head + "BSgate(0.1, 0.2) | 0\n")
    with pytest.raises(ValueError, match="starts with 'name <name>'"):
        parse_blackbird("version 1.0\n")
