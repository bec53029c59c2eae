"""CLI for issue 6: --loss/--detector-efficiency/--shots/--train-noise-bits and cutoff-study."""

from __future__ import annotations

import argparse
import csv

import pytest

from conftest import assert_golden
from hybridcv.cli.app import build_parser, main
from hybridcv.cli.common import beyond_from_args
from hybridcv.cli.cutoff_cmd import parse_cutoffs
from hybridcv.records import load_records, run_id

pytestmark = pytest.mark.usefixtures("isolated_cache")


def test_train_noise_flag_enters_record_and_run_id(tmp_path):
    assert main(["train", "--kind", "classical", "--modes", "1", "--seeds", "1", "--epochs", "1",
                 "--train-noise-bits", "6", "--loss", "0.5", "--quiet", "--no-figures",
                 "--out", str(tmp_path / "b")]) == 0
    (rec,) = load_records(tmp_path / "b")
    assert rec["options"] == {"train_noise_bits": 6.0}  # --loss: no photons in a classical net
    plain_id = run_id(rec["spec"], rec["train_config"], rec["seed"])
    assert rec["run_id"] == run_id(rec["spec"], rec["train_config"], rec["seed"],
                                   rec["options"]) != plain_id


def test_compare_flags_apply_loss_to_a_and_noise_to_both(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "--seeds", "1", "--epochs", "1", "--cutoff", "3", "--a-max", "0.14",
                 "--loss", "0.8", "--detector-efficiency", "0.95", "--train-noise-bits", "5",
                 "--out", str(out), "--quiet", "--no-figures"]) == 0
    recs = {r["spec"]["kind"]: r for r in load_records(out)}
    assert recs["hybrid"]["options"] == {"loss": 0.8, "detector_efficiency": 0.95,
                                         "train_noise_bits": 5.0}
    assert recs["classical"]["options"] == {"train_noise_bits": 5.0}
    assert recs["hybrid"]["a_max"] == 0.14
    assert_golden(list(recs.values()), expect=2)


def test_beyond_flags_become_the_run_physics():
    from hybridcv.cli.common import run_from_args
    from hybridcv.models.physics import Physics

    args = argparse.Namespace(loss=None, detector_efficiency=None, shots=None,
                              train_noise_bits=None)
    assert beyond_from_args(args) == {}
    args.shots, args.loss = 50, 1.0
    assert beyond_from_args(args) == {"shots": 50}
    args.train_noise_bits = 6
    assert beyond_from_args(args) == {"shots": 50, "train_noise_bits": 6.0}
    parsed = build_parser().parse_args(["train", "--cutoff", "3", "--a-max", "0.14",
                                        "--shots", "50", "--train-noise-bits", "6"])
    run = run_from_args(parsed)
    assert run.physics == Physics(shots=50) and run.training.train_noise_bits == 6.0
    assert run.options_record() == {"shots": 50, "train_noise_bits": 6.0}
    assert callable(run.forward(0.14))


@pytest.mark.parametrize("argv,needle", [
    (["--loss", "1.5"], "--loss must be a transmissivity in [0, 1], got 1.5"),
    (["--detector-efficiency", "-0.2"], "--detector-efficiency must be a transmissivity"),
    (["--shots", "0"], "--shots must be >= 1, got 0"),
    (["--train-noise-bits", "0"], "--train-noise-bits must be > 0"),
])
def test_bad_beyond_flags_exit_2(tmp_path, capsys, argv, needle):
    code = main(["train", "--cutoff", "3", "--a-max", "0.1", "--epochs", "1", "--seeds", "1",
                 "--out", str(tmp_path / "x"), "--quiet"] + argv)
    assert code == 2
    assert needle in capsys.readouterr().err


def test_cutoff_study_small(tmp_path, capsys, monkeypatch):
    import hybridcv.models.amax

    # skip the a_max search (tested in tests/models/test_amax.py): cutoff 3 gives 0.144
    monkeypatch.setattr(hybridcv.models.amax, "resolve_a_max", lambda spec: 0.144)
    out = tmp_path / "cut"
    assert main(["cutoff-study", "--cutoffs", "3", "--seeds", "2", "--epochs", "2",
                 "--out", str(out)]) == 0
    with open(out / "cutoff_study.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(int(r["cutoff"]), int(r["seed"])) for r in rows] == [(3, 0), (3, 1)]
    for r in rows:
        assert 0 < float(r["min_trace"]) <= 1 and 0 < float(r["a_max"]) < 1
        # squeezing in dB is 10 log10(e^{2r}) of the trained max |r|
        assert abs(float(r["max_squeezing_db"]) - 8.685889638 * float(r["max_r"])) < 1e-6
    assert (out / "cutoff_study.png").exists() and (out / "cutoff_study.svg").exists()
    assert (out / "cutoff_summary.csv").exists()
    assert len(load_records(out)) == 2
    assert "| 3 | 2 |" in capsys.readouterr().out


def test_parse_cutoffs():
    assert parse_cutoffs("3-11") == list(range(3, 12))
    assert parse_cutoffs("3-5,8, 5") == [3, 4, 5, 8]
    for bad, needle in (("1,3", "cutoff 1 is < 2"), ("x", "cannot read 'x'"),
                        ("9-4", "cannot read '9-4'"), (",", "no cutoff")):
        with pytest.raises(ValueError, match=needle):
            parse_cutoffs(bad)
