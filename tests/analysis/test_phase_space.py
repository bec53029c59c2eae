"""The gate progression (analysis.phase_space) and `hybridcv wigner`: the last stage's <x> is the
network's homodyne readout, the Wigner moments equal the Fock moments, every gate is a stage."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import DATA
from hybridcv.analysis.phase_space import add_wigner, gate_progression, summary
from hybridcv.cli.app import main
from hybridcv.data import load_dataset
from hybridcv.fock.circuit import cv_layer_ops
from hybridcv.models.hybrid import hybrid_forward
from hybridcv.models.network import init_params
from hybridcv.models.spec import HybridSpec
from hybridcv.models.vocab import CV_NAMES


@pytest.fixture(scope="module")
def network():
    spec = HybridSpec(2, 2, 6, a_max=0.3)
    return spec, init_params(spec, jax.random.PRNGKey(3), 0.3), load_dataset().x_val[5]


def test_last_stage_is_the_readout_and_wigner_moments_match(network):
    spec, params, x = network
    stages = gate_progression(spec, params, 0.3, x)
    assert [s.label for s in stages] == ["encoding"] + [f"L{layer} {g}" for layer in (1, 2)
                                                         for g in ("U1", "S", "U2", "D", "K")]
    fwd = hybrid_forward(spec, params, jnp.asarray(x[None]), 0.3)
    np.testing.assert_allclose(stages[-1].quad_x, np.asarray(fwd.xq[0]), atol=1e-5)
    assert abs(stages[-1].trace - float(fwd.trace[0])) < 1e-5
    add_wigner(stages, extent=7.0, points=201)
    for row in summary(stages):
        assert abs(row["wigner_x"] - row["quad_x"]) < 1e-4, row
        assert abs(row["wigner_p"] - row["quad_p"]) < 1e-4, row
        assert abs(row["wigner_norm"] - row["trace"]) < 1e-4, row


def test_every_gate_is_one_stage(network):
    spec, params, x = network
    stages = gate_progression(spec, params, 0.3, x, every_gate=True)
    n_ops = sum(len(cv_layer_ops({n: params["cv"][n][layer] for n in CV_NAMES}, range(2)))
                for layer in range(2))
    assert len(stages) == 1 + n_ops
    assert stages[1].label == "L1 BS(0,1)"
    grouped = gate_progression(spec, params, 0.3, x)
    np.testing.assert_allclose(stages[-1].quad_x, grouped[-1].quad_x, atol=1e-6)


def test_wigner_command_writes_the_figure_and_strict_json(tmp_path):
    out = tmp_path / "w"
    src = DATA / "records_v1"
    code = main(["wigner", str(src), "--seed", "0", "--modes", "1", "--sample", "3",
                 "--points", "41", "-o", str(out)])
    assert code == 2  # two hybrid runs of seed 0 (one lossy): the message lists them
    rid = next(p.stem for p in (src / "runs").glob("*.json")
               if json.loads(p.read_text())["spec"]["kind"] == "hybrid"
               and not json.loads(p.read_text()).get("options"))
    assert main(["wigner", str(src), "--run-id", rid, "--sample", "3", "--points", "41",
                 "-o", str(out)]) == 0
    assert (out / "wigner.png").stat().st_size > 0 and (out / "wigner.svg").is_file()
    report = json.loads((out / "wigner.json").read_text())
    assert report["run_id"] == rid and report["sample"] == 3
    assert len(report["stages"]) == 6 and abs(sum(report["probs"]) - 1) < 1e-5
    assert main(["wigner", str(src), "--run-id", rid, "--sample", "300", "-o",
                 str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
