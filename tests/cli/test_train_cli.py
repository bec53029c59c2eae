"""`hybridcv train`, `compare` and `amax` from the command line: outputs and bad input."""

from __future__ import annotations

import json
import shutil

import pytest

from conftest import DATA, assert_golden
from hybridcv.cli.app import main
from hybridcv.records import load_records


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path / "cache"))


def test_train_writes_records_and_figures(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["train", "--kind", "classical", "--modes", "1", "--layers", "1", "--seeds", "2",
                 "--epochs", "3", "--out", str(out)])
    assert code == 0
    recs = load_records(out)
    assert sorted(r["seed"] for r in recs) == [0, 1]
    for r in recs:
        assert len(r["metrics"]["val_acc"]) == 4 and r["n_params"] == 69
        assert {"device", "versions", "wall_time_s", "params", "min_trace"} <= set(r)
    assert (out / "accuracy_curves.png").exists() and (out / "activations.svg").exists()
    assert "69 parameters" in capsys.readouterr().out
    assert_golden(recs, expect=2)


def test_compare_small(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["compare", "--seeds", "2", "--epochs", "2", "--cutoff", "4", "--out", str(out),
                 "--no-figures"])
    assert code == 0
    text = capsys.readouterr().out
    assert "A: hybrid M=2 L=1 D=4 | 120 |" in text and "B: classical 8-10-2-4 | 124 |" in text
    assert "linear SVM" in text
    summary = json.loads((out / "compare.json").read_text())
    assert summary["networks"]["B: classical 8-10-2-4"]["runs"] == 2
    assert len(load_records(out)) == 4


def test_amax_cli(capsys):
    assert main(["amax", "--modes", "1", "--layers", "1", "--cutoff", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["initial_guess"] == 1.14 and 0 < out["a_max"] < 1.14


@pytest.mark.parametrize("argv,needle", [
    (["train", "--modes", "0"], "modes must be >= 1, got 0"),
    (["train", "--layers", "0"], "layers must be >= 1, got 0"),
    (["train", "--cutoff", "1"], "cutoff must be >= 2, got 1"),
    (["train", "--a-max", "0"], "a_max must be a finite number > 0, got 0.0"),
    (["train", "--kind", "quantum"], "unknown kind 'quantum'"),
    (["train", "--epochs", "0"], "epochs must be >= 1, got 0"),
    (["train", "--seeds", "0"], "--seeds must be >= 1, got 0"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, argv, needle):
    code = main(argv + ["--out", str(tmp_path / "x"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("hybridcv: error:") and needle in err and err.count("\n") == 1


def test_output_under_a_file(tmp_path, capsys):
    # a folder that cannot be created, for root too: its parent is a regular file
    parent = tmp_path / "plain-file"
    parent.write_text("x")
    code = main(["train", "--kind", "classical", "--out", str(parent / "sub"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and f"'{parent}' is a file, not a folder" in err
    assert err.count("\n") == 1 and parent.read_text() == "x"


def test_uncreatable_output_folder(capsys):
    # /proc refuses new folders to root as well (the root-proof form of a read-only parent)
    code = main(["train", "--kind", "classical", "--out", "/proc/hybridcv-test/sub", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot create output folder" in err and "/proc/hybridcv-test" in err
    assert err.count("\n") == 1


def test_output_path_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    code = main(["train", "--kind", "classical", "--epochs", "1", "--out", str(f), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "output folder" in err and str(f) in err


def test_train_with_parameter_shift_gradient(tmp_path):
    out = tmp_path / "ps"
    code = main(["train", "--kind", "hybrid", "--modes", "1", "--layers", "1", "--cutoff", "3",
                 "--a-max", "0.2", "--seeds", "1", "--epochs", "1", "--gradient",
                 "parameter_shift", "--out", str(out), "--quiet", "--no-figures"])
    assert code == 0
    (rec,) = load_records(out)
    assert rec["train_config"]["gradient"] == "parameter_shift"
    assert_golden([rec], expect=1)


def test_train_resumes_and_keeps_another_study_s_manifest(tmp_path, capsys):
    from hybridcv.sweep.executors import read_manifest

    out = tmp_path / "t"
    base = ["train", "--kind", "classical", "--modes", "1", "--epochs", "1", "--no-figures",
            "--out"]  # not --quiet: the outcome line is what this test reads
    assert main(base + [str(out), "--seeds", "1"]) == 0
    assert "1 runs trained, 0 already done" in capsys.readouterr().err
    assert main(base + [str(out), "--seeds", "2"]) == 0  # seed 0 is there: only seed 1 trains
    assert "1 runs trained, 1 already done" in capsys.readouterr().err
    assert read_manifest(out).n_runs == 2  # the command's own manifest follows it
    study = shutil.copytree(DATA / "records_v1", tmp_path / "study")
    assert main(base + [str(study), "--seeds", "1"]) == 0
    assert read_manifest(study).name == "v1-fixture"  # another study's manifest stays
    assert len(load_records(study)) == 5
