"""The two packaged protocols (issue 22): their settings, how they reach specs, training
configs, studies and records, and the data split and SVM baseline of the authors' code."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.data import load_dataset, svm_baseline
from hybridcv.models import HybridSpec, init_params
from hybridcv.protocol import Protocol, load_protocol, match_protocol, packaged_protocols
from hybridcv.sweep.study_file import configure, load_study, study_from_dict
from hybridcv.train import TrainConfig
from hybridcv.train.objective_fn import objective


def test_packaged_protocols_and_their_settings() -> None:
    assert set(packaged_protocols()) >= {"paper-text", "paper-code"}
    text, code = load_protocol("paper-text"), load_protocol("paper-code")
    assert text == Protocol()  # the text is every default
    assert code.train_settings() == {"learning_rate": 0.005, "l1": 0.0, "l2": 0.1,
                                     "split": "onehot"}
    assert code.spec_options("hybrid") == {"legacy_block_scaling": True,
                                           "amplitude_init": "constant"}
    assert code.spec_options("classical") == {"input_activation": "linear"}
    assert (code.untrained_epoch, code.trained_epoch, code.statistic) == (6, 196, "max")
    assert code.checkpoint_epochs(200) == (6, 196) and code.checkpoint_epochs(5) == ()
    # every choice of each protocol names its evidence
    for p in (text, code):
        assert set(p.evidence_of) >= {"learning_rate", "l1", "l2", "split", "amplitude_init",
                                      "legacy_block_scaling", "input_activation", "statistic",
                                      "untrained_epoch", "trained_epoch"}
    assert "96fee51" in code.evidence_of["learning_rate"]
    assert "ac6f717" in code.evidence_of["split"]


def test_bad_protocols_name_the_value(tmp_path) -> None:
    with pytest.raises(ValueError, match="'nope' is neither a packaged protocol"):
        load_protocol("nope")
    bad = tmp_path / "p.toml"
    bad.write_text('name = "p"\n[train]\nsplit = "diagonal"\n')
    with pytest.raises(ValueError, match="split 'diagonal'"):
        load_protocol(str(bad))
    bad.write_text('name = "p"\n[report]\nstatistic = "mean"\n')
    with pytest.raises(ValueError, match="statistic 'mean'"):
        load_protocol(str(bad))
    bad.write_text('name = "p"\n[train]\nmomentum = 0.9\n')
    with pytest.raises(ValueError, match="unknown key.*'momentum'"):
        load_protocol(str(bad))
    with pytest.raises(ValueError, match="l2"):
        TrainConfig(l2=-1.0)
    with pytest.raises(ValueError, match="split"):
        TrainConfig(split="onehot-ish")


def test_onehot_split_is_the_split_stratified_on_reversed_labels() -> None:
    from sklearn.model_selection import train_test_split

    text, code = load_dataset("integer"), load_dataset("onehot")
    # the same class counts, another draw
    assert np.bincount(code.y_val).tolist() == np.bincount(text.y_val).tolist() == [75, 75, 76,
                                                                                   74]
    x, y = code.x_all, code.y_all
    _, xv, _, yv = train_test_split(x, y, train_size=0.7, random_state=17, stratify=3 - y)
    np.testing.assert_array_equal(xv, code.x_val)
    np.testing.assert_array_equal(yv, code.y_val)
    shared = {tuple(r) for r in text.x_val} & {tuple(r) for r in code.x_val}
    assert len(shared) == 90  # docs/method.md §12


def test_svm_baseline_per_split() -> None:
    assert round(svm_baseline("onehot")["val_accuracy"], 3) == 0.723  # the paper's "0.72"
    assert round(svm_baseline("onehot")["train_accuracy"], 3) == 0.750
    assert round(svm_baseline("integer")["val_accuracy"], 3) == 0.740
    with pytest.raises(ValueError, match="split 'x'"):
        svm_baseline("x")


def test_l2_term_of_the_objective_by_hand() -> None:
    spec = HybridSpec(2, 1, cutoff=5, a_max=0.3)
    params = init_params(spec, jax.random.PRNGKey(0))
    probs = jnp.array([[0.7, 0.1, 0.1, 0.1], [0.2, 0.2, 0.5, 0.1]])
    y = jnp.array([0, 2])
    ce = -np.log([0.7, 0.5]).mean()
    amps = np.concatenate([np.ravel(params["cv"][n]) for n in ("r", "a")])
    got, _ = objective(probs, y, params, l1=0.0, l2=0.1)
    np.testing.assert_allclose(float(got), ce + 0.1 * np.sum(amps ** 2), rtol=1e-6)
    both, _ = objective(probs, y, params, l1=0.01, l2=0.1)
    np.testing.assert_allclose(float(both), float(got) + 0.01 * np.sum(np.abs(amps)), rtol=1e-6)


def test_default_config_keeps_its_run_id_keys() -> None:
    # l2 and split stay out of a text-protocol run's id (the shipped study's ids hold)
    assert set(TrainConfig().to_dict()) == {"epochs", "batch_size", "learning_rate", "l1",
                                            "adam_eps"}
    code = TrainConfig(**load_protocol("paper-code").train_settings()).to_dict()
    assert code["l2"] == 0.1 and code["split"] == "onehot" and code["learning_rate"] == 0.005


def test_paper_code_study_is_the_paper_grid_under_the_code_protocol() -> None:
    text, code = load_study("paper"), load_study("paper-code")
    assert code.protocol.name == "paper-code" and text.protocol.name == "paper-text"
    cells = {e.key() for e in text.entries}
    assert cells <= {e.key() for e in code.entries}  # cell for cell
    extra = {e.key() for e in code.entries} - cells
    assert extra == {("hybrid", m, layer, 9) for m in (2, 3) for layer in range(1, 6)}
    h = next(e for e in code.entries if e.kind == "hybrid").spec
    c = next(e for e in code.entries if e.kind == "classical").spec
    assert (h.legacy_block_scaling, h.amplitude_init, c.input_activation) == (True, "constant",
                                                                              "linear")
    assert code.train.learning_rate == 0.005 and code.train.l2 == 0.1 and code.train.l1 == 0.0
    assert code.train.split == "onehot" and code.train.checkpoint_epochs == (6, 196)
    # the text study's manifest does not change: no protocol key, no spec keys added
    assert "protocol" not in text.to_dict()
    assert all(set(g) <= {"kind", "modes", "layers", "cutoffs", "seeds", "chunk_size"}
               for g in text.to_dict()["group"])


def test_file_keys_win_over_their_protocol_and_the_command_line_over_the_file() -> None:
    table = {"name": "s", "protocol": "paper-code", "train": {"learning_rate": 0.002},
             "group": [{"kind": "hybrid", "modes": 2, "layers": 1, "cutoffs": [5], "seeds": 1,
                        "amplitude_init": "uniform"}]}
    study = study_from_dict(table)
    spec = study.entries[0].spec
    assert study.train.learning_rate == 0.002 and study.train.l2 == 0.1
    assert spec.amplitude_init == "uniform" and spec.legacy_block_scaling
    # configure(protocol=...) replaces the file's protocol and its keys of the protocol's settings
    text = configure("compare", packaged_only=True, protocol="paper-code", seeds=[0])
    assert text.protocol.name == "paper-code" and text.train.learning_rate == 0.005
    again = configure("paper-code", packaged_only=True, protocol="paper-text", seeds=[0],
                      train={"learning_rate": 0.01})
    assert again.train.learning_rate == 0.01 and again.train.split == "integer"
    assert not again.entries[0].spec.legacy_block_scaling


def test_match_protocol() -> None:
    text = HybridSpec(2, 1).to_dict()
    assert match_protocol(text, TrainConfig().to_dict()) == "paper-text"
    code_spec = HybridSpec(2, 1, legacy_block_scaling=True, amplitude_init="constant").to_dict()
    code_cfg = TrainConfig(**load_protocol("paper-code").train_settings()).to_dict()
    assert match_protocol(code_spec, code_cfg) == "paper-code"
    assert match_protocol(text, TrainConfig(l1=0.1).to_dict()) is None
    assert match_protocol(code_spec, TrainConfig().to_dict()) is None
