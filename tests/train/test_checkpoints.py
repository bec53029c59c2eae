"""Checkpoint epochs: parameters kept after chosen epochs, out of the run id, taken back by
``--epoch`` in noise, export and wigner."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hybridcv.cli.app import main
from hybridcv.models.spec import ClassicalSpec, HybridSpec
from hybridcv.records import load_records, record_at_epoch, record_epochs, record_network
from hybridcv.sweep.study_file import study_from_dict
from hybridcv.train import Run, TrainConfig, paper_data, predict_probs, train_run
from hybridcv.train.config import parse_epochs

pytestmark = pytest.mark.usefixtures("isolated_cache")


def test_parse_epochs():
    assert parse_epochs("0, 1,last,1", 5) == (0, 1, 5)
    assert parse_epochs([3, "last"], 3) == (3,)
    assert parse_epochs((), 5) == ()
    for bad in ("7", "x", [-1], [1.5], [True]):
        with pytest.raises(ValueError, match=r"checkpoint epoch .* \[0, 5\]"):
            parse_epochs(bad, 5)
    with pytest.raises(ValueError, match="checkpoint epoch 4"):
        TrainConfig(epochs=3, checkpoint_epochs=(4,))


def test_checkpoint_equals_a_shorter_run_and_keeps_the_run_id():
    """The parameters kept after epoch 2 of a 3-epoch run are those a 2-epoch run ends with
    (same seed: the epochs' shuffles depend on the seed only), the run id is that of a run
    without checkpoints, and the validation accuracy of the checkpoint's network is the
    record's val_acc at that epoch."""
    spec = ClassicalSpec(modes=2, layers=1)
    data = paper_data()
    with_ck = train_run(Run(spec, TrainConfig(epochs=3, checkpoint_epochs=(0, 1, 2, 3))), [4],
                            data=data)[0]
    plain = train_run(Run(spec, TrainConfig(epochs=3)), [4], data=data)[0]
    short = train_run(Run(spec, TrainConfig(epochs=2)), [4], data=data)[0]
    assert sorted(with_ck["checkpoints"]) == ["1", "2"]  # 0 and 3 are initial_params/params
    assert "checkpoints" not in plain
    assert with_ck["run_id"] == plain["run_id"]
    assert record_epochs(with_ck) == [0, 1, 2, 3] and record_epochs(plain) == [0, 3]
    at2 = record_network(record_at_epoch(with_ck, 2))
    end2 = record_network(short)
    for a, b in zip(np.concatenate([np.ravel(v) for v in _leaves(at2.params)]),
                    np.concatenate([np.ravel(v) for v in _leaves(end2.params)]), strict=True):
        assert a == b
    ds_x, ds_y = np.asarray(data.x_val), np.asarray(data.y_val)
    acc = np.mean(np.argmax(predict_probs(record_at_epoch(with_ck, 2), ds_x), -1) == ds_y)
    assert acc == pytest.approx(with_ck["metrics"]["val_acc"][2], abs=1e-6)
    assert record_at_epoch(with_ck, 0)["params"] == with_ck["initial_params"]
    assert record_at_epoch(with_ck, 3)["params"] == with_ck["params"]
    with pytest.raises(ValueError, match=r"holds the parameters of epochs \[0, 3\], not 2"):
        record_at_epoch(plain, 2)


def _leaves(tree):
    import jax

    return jax.tree_util.tree_leaves(tree)


def test_study_file_checkpoints_are_recorded_not_defining():
    base = {"name": "s", "group": [{"kind": "classical", "modes": 1, "layers": 1, "seeds": 1}]}
    ck = {**base, "train": {"epochs": 4, "checkpoint_epochs": [1, "last"]}}
    s1 = study_from_dict({**base, "train": {"epochs": 4}})
    s2 = study_from_dict(ck)
    assert s2.train.checkpoint_epochs == (1, 4)
    assert s1.definition() == s2.definition()  # adding checkpoints to a study resumes it
    assert [t.run_ids for t in s1.tasks()] == [t.run_ids for t in s2.tasks()]
    assert s2.to_dict()["train"]["checkpoint_epochs"] == [1, 4]
    with pytest.raises(ValueError, match="checkpoint_epochs"):
        study_from_dict({**base, "train": {"checkpoint_epochs": "1,2"}})


def test_cli_checkpoints_and_epoch(tmp_path, capsys):
    out = tmp_path / "A"
    assert main(["train", "--modes", "1", "--layers", "1", "--cutoff", "3", "--seeds", "1",
                 "--epochs", "3", "--checkpoint-epochs", "1", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    (rec,) = load_records(out)
    assert sorted(rec["checkpoints"]) == ["1"]
    exp = tmp_path / "exp"
    assert main(["export", str(out), "--format", "blackbird", "--epoch", "1",
                 "--out", str(exp)]) == 0
    manifest = json.loads((exp / "manifest.json").read_text())
    assert manifest["epoch"] == 1
    capsys.readouterr()
    assert main(["export", str(out), "--format", "blackbird", "--epoch", "2",
                 "--out", str(tmp_path / "e2")]) == 2
    err = capsys.readouterr().err
    assert "holds the parameters of epochs [0, 1, 3], not 2" in err
    assert main(["train", "--kind", "classical", "--modes", "1", "--layers", "1", "--epochs",
                 "3", "--checkpoint-epochs", "9", "--out", str(tmp_path / "B"),
                 "--quiet"]) == 2
    assert "checkpoint epoch 9" in capsys.readouterr().err


def test_hybrid_checkpoint_record(tmp_path):
    spec = HybridSpec(modes=1, layers=1, cutoff=3, a_max=0.3)
    rec = train_run(Run(spec, TrainConfig(epochs=2, checkpoint_epochs=(1,))), [0])[0]
    net = record_network(record_at_epoch(rec, 1))
    assert net.a_max == pytest.approx(0.3)
    assert record_epochs(rec) == [0, 1, 2]


def test_train_figures_at_a_checkpoint(tmp_path, capsys):
    out = tmp_path / "B"
    argv = ["train", "--kind", "classical", "--modes", "1", "--layers", "1", "--seeds", "1",
            "--epochs", "3", "--out", str(out), "--quiet"]
    assert main(argv + ["--epoch", "2"]) == 2  # not kept: refused before training
    assert "--epoch 2: the records will hold epochs [0, 3]" in capsys.readouterr().err
    assert not (out / "runs").exists()
    assert main(argv + ["--epoch", "2", "--checkpoint-epochs", "2"]) == 0
    assert (out / "activations.png").exists()
