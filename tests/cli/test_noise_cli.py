"""``hybridcv noise``: run selection, table, summary and figures; bad input exits 2, one line."""

from __future__ import annotations

import csv
import json

import jax
import pytest

from hybridcv.cli.app import COMMANDS, main
from hybridcv.models.network import init_params
from hybridcv.models.spec import ClassicalSpec, HybridSpec
from hybridcv.noise.select import select_record
from hybridcv.records import record_run_id, tree_to_lists, write_record
from hybridcv.train import TrainConfig

# 2 ENOB values x 3 draws: the grid shape of tests/noise/test_curves.py, whose compiled program
# (same spec, same data) this file then reuses when both run in one session
GRID = ["--bits-min", "1", "--bits-max", "4", "--bits-step", "3", "--draws", "3"]
# the authors rank by final training accuracy; set it by hand so the choice is known
RANK = [0.50, 0.70, 0.60]


def _record(spec, seed: int, final_train_acc: float, a_max: float | None) -> dict:
    """A run record as ``train_run`` writes it, with the initial parameters as the trained
    ones (no training: its compilation would dominate this file's run time)."""
    params = tree_to_lists(init_params(spec, jax.random.PRNGKey(seed), a_max))
    acc = [0.25, final_train_acc]
    rec = {"record_version": 1, "spec": spec.to_dict(),
           "train_config": TrainConfig(epochs=1).to_dict(), "a_max": a_max,
           "n_params": spec.n_params, "seed": seed,
           "metrics": {"train_acc": acc, "val_acc": acc, "train_loss": [1.4, 1.3],
                       "val_loss": [1.4, 1.3], "min_trace": [1.0, 1.0]},
           "max_val_acc": final_train_acc, "final_val_acc": final_train_acc,
           "final_train_acc": final_train_acc, "initial_params": params, "params": params}
    rec["run_id"] = record_run_id(rec)
    return rec


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Three hybrid and three classical runs in a study folder."""
    root = tmp_path_factory.mktemp("study")
    recs = {}
    for spec, a_max in ((HybridSpec(2, 1, cutoff=5, a_max=0.3), 0.3), (ClassicalSpec(2, 1), None)):
        recs[spec.kind] = [_record(spec, seed, v, a_max) for seed, v in enumerate(RANK)]
        for r in recs[spec.kind]:
            write_record(root, r)
    return root, recs


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_registered():
    assert "noise_cmd" in COMMANDS


def test_select_record():
    recs = [{"run_id": c, "final_train_acc": v, "final_val_acc": 1 - v}
            for c, v in zip("abcd", [0.5, 0.7, 0.6, 0.7], strict=True)]
    assert select_record(recs, "median")["run_id"] == "c"       # 0.5 0.6 [0.7 0.7]: lower middle
    assert select_record(recs, "best")["run_id"] == "b"         # tie at 0.7: first run id
    assert select_record(recs, "best", "final_val_acc")["run_id"] == "a"
    assert select_record(recs[:3], "median")["run_id"] == "c"


def test_per_gate_run_writes_table_summary_and_figures(study, tmp_path, capsys):
    root, recs = study
    out = tmp_path / "noise"
    assert main(["noise", str(root), "--per-gate", "--out", str(out), *GRID]) == 0
    stdout = capsys.readouterr().out
    assert "near ideal (val)" in stdout and "[paper 6.3]" in stdout

    rows = _read_csv(out / "noise_curves.csv")
    combos = {(r["figure"], r["kind"], r["group"]) for r in rows}
    assert combos == {("4a", "hybrid", "all"), ("4a", "classical", "all"),
                      ("4b", "hybrid", "displacement"), ("4b", "hybrid", "squeezing"),
                      ("4b", "hybrid", "kerr"), ("4b", "hybrid", "interferometer")}
    assert len(rows) == 6 * 2
    assert sorted({float(r["bits"]) for r in rows}) == [1.0, 4.0]
    for col in ("val_acc_mean", "val_acc_sd", "train_acc_mean", "train_acc_sd"):
        assert all(0.0 <= float(r[col]) <= 1.0 for r in rows)
    assert len(_read_csv(out / "noise_draws.csv")) == 6 * 2 * 3

    summary = json.loads((out / "noise_summary.json").read_text())
    assert summary["settings"]["draws"] == 3 and summary["settings"]["other_bits"] == 32.0
    median = {k: rs[2]["run_id"] for k, rs in recs.items()}   # final_train_acc 0.60
    best = recs["hybrid"][1]["run_id"]                          # final_train_acc 0.70
    for e in summary["curves"]:
        want = median[e["kind"]] if e["figure"] == "4a" else best
        assert e["run_id"] == want, (e["figure"], e["kind"], e["group"])
        assert e["selection"] == ("median" if e["figure"] == "4a" else "best")
        for split in ("val", "train"):
            ni = e["near_ideal"][split]
            assert ni["threshold"] == pytest.approx(0.9 * e[f"clean_{split}_acc"])
            assert ni["status"] in ("ok", "below_grid", "not_reached")
        if e["kind"] == "hybrid":
            assert 0.0 < e["amplitude_range"] < 1.0
    for name in ("fig4a_enob", "fig4b_enob_per_gate"):
        for ext in ("png", "svg"):
            assert (out / f"{name}.{ext}").stat().st_size > 1000


def test_gate_group_skips_the_classical_net(study, tmp_path, capsys):
    root, recs = study
    out = tmp_path / "kerr"
    code = main(["noise", str(root), "--group", "kerr", "--select", "best", "--out", str(out),
                 "--no-figures", *GRID])
    assert code == 0
    assert "classical network skipped" in capsys.readouterr().err
    rows = _read_csv(out / "noise_curves.csv")
    assert {(r["kind"], r["group"], r["run_id"]) for r in rows} == {
        ("hybrid", "kerr", recs["hybrid"][1]["run_id"])}
    assert not list(out.glob("*.png"))


@pytest.mark.parametrize("extra, message", [
    (["--bits-min", "0"], "bits_min must be > 0"),
    (["--bits-min", "1", "--bits-max", "-3"], "bits_max must be > 0"),
    (["--bits-step", "0"], "bits_step must be a finite number > 0, got 0.0"),
    (["--group", "phases"], "unknown noise group 'phases'; allowed: all, displacement"),
    (["--draws", "0"], "--draws must be >= 1, got 0"),
    (["--modes", "3"], "no trained run record"),
])
def test_bad_input_is_one_line_exit_2(study, tmp_path, capsys, extra, message):
    root, _ = study
    code = main(["noise", str(root), "--out", str(tmp_path / "o"), "-q", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("hybridcv: error: ")
    assert message in err


def test_folder_without_a_trained_record(tmp_path, capsys):
    assert main(["noise", str(tmp_path / "missing")]) == 2
    assert "no such folder" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["noise", str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds no trained run records" in err
    # a record without parameters (an untrained or summary-only record) is not usable
    (empty / "x.json").write_text(json.dumps({"spec": {"kind": "classical", "modes": 2,
                                                       "layers": 1}, "metrics": {}}))
    assert main(["noise", str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no trained run record (with parameters)" in err


def test_per_gate_needs_a_hybrid(study, tmp_path, capsys):
    root, recs = study
    only = tmp_path / "classical"
    for r in recs["classical"]:
        write_record(only, dict(r))
    assert main(["noise", str(only), "--per-gate", "-q"]) == 2
    assert "--per-gate needs a trained hybrid record" in capsys.readouterr().err


def test_the_help_names_the_files_the_analysis_writes() -> None:
    import hybridcv.analysis.noise_analysis as lib
    import hybridcv.cli.noise_cmd as cmd

    for name in ("CURVES_CSV", "DRAWS_CSV", "SUMMARY_JSON", "DISTRIBUTION_CSV",
                 "DISTRIBUTION_JSON", "DISTRIBUTION_FIG"):
        assert getattr(cmd, name) == getattr(lib, name), name
        assert getattr(lib, name) in cmd.EPILOG, name
