"""``hybridcv noise --distribution``: near-ideal ENOB over every well-trained network and several
noise seeds, summarised per kind and gate group (issue 15 item 5)."""

from __future__ import annotations

import csv
import json
import math

import jax
import pytest

from hybridcv.analysis.enob_distribution import plot_distribution, summarize
from hybridcv.cli.app import main
from hybridcv.models.network import init_params
from hybridcv.models.spec import ClassicalSpec, HybridSpec
from hybridcv.records import record_run_id, tree_to_lists, write_record
from hybridcv.train import TrainConfig

# the grid of tests/cli/test_noise_cli.py (same compiled program when both run in one session)
GRID = ["--bits-min", "1", "--bits-max", "4", "--bits-step", "3", "--draws", "3"]
MAX_VAL = [0.80, 0.60, 0.75]  # two of three well trained (> 0.72)


def _record(spec, seed: int, max_val_acc: float, a_max: float | None) -> dict:
    params = tree_to_lists(init_params(spec, jax.random.PRNGKey(seed), a_max))
    acc = [0.25, max_val_acc]
    rec = {"record_version": 1, "spec": spec.to_dict(),
           "train_config": TrainConfig(epochs=1).to_dict(), "a_max": a_max,
           "n_params": spec.n_params, "seed": seed,
           "metrics": {"train_acc": acc, "val_acc": acc, "train_loss": [1.4, 1.3],
                       "val_loss": [1.4, 1.3], "min_trace": [1.0, 1.0]},
           "max_val_acc": max_val_acc, "final_val_acc": max_val_acc,
           "final_train_acc": max_val_acc, "argmax_val_epoch": 1, "min_trace": 1.0,
           "wall_time_s": 0.0, "ensemble_size": 3, "initial_params": params, "params": params}
    rec["run_id"] = record_run_id(rec)
    return rec


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("dist")
    recs = {}
    for spec, a_max in ((HybridSpec(2, 1, cutoff=5, a_max=0.3), 0.3), (ClassicalSpec(2, 1), None)):
        recs[spec.kind] = [_record(spec, s, v, a_max) for s, v in enumerate(MAX_VAL)]
        for r in recs[spec.kind]:
            write_record(root, r)
    return root, recs


def test_distribution_over_networks_seeds_and_gate_groups(study, tmp_path, capsys):
    root, recs = study
    out = tmp_path / "dist"
    assert main(["noise", str(root), "--distribution", "--per-gate", "--noise-seeds", "2",
                 "--out", str(out), *GRID]) == 0
    captured = capsys.readouterr()
    assert "hybrid: 2 of 3 networks well trained" in captured.err
    with open(out / "enob_distribution.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # hybrid: 2 networks x (all + 4 gate groups) x 2 seeds; classical: 2 networks x 2 seeds
    assert len(rows) == 2 * 5 * 2 + 2 * 2
    well = {k: {r["run_id"] for r in rs if r["max_val_acc"] > 0.72} for k, rs in recs.items()}
    for kind in ("hybrid", "classical"):
        assert {r["run_id"] for r in rows if r["kind"] == kind} == well[kind]
    assert {r["noise_seed"] for r in rows} == {"0", "1"}
    assert {r["group"] for r in rows if r["kind"] == "hybrid"} == {
        "all", "displacement", "squeezing", "kerr", "interferometer"}
    summary = json.loads((out / "enob_distribution.json").read_text())
    assert summary["settings"]["noise_seeds"] == 2 and summary["settings"]["draws"] == 3
    by = {(s["kind"], s["group"]): s for s in summary["summary"]}
    assert by[("hybrid", "all")]["networks"] == 2 and by[("hybrid", "all")]["curves"] == 4
    assert by[("hybrid", "all")]["paper"] == 6.3 and by[("classical", "all")]["paper"] == 5.5
    assert "hybrid    all" in captured.out and "[paper 6.3]" in captured.out
    for ext in ("png", "svg"):
        assert (out / f"fig4c_enob_distribution.{ext}").stat().st_size > 1000


def test_seed_zero_is_the_curve_of_plain_noise(study, tmp_path):
    """Noise seed 0 of a network is the curve ``hybridcv noise --seed 0`` computes for it."""
    root, recs = study
    out = tmp_path / "d"
    assert main(["noise", str(root), "--distribution", "--noise-seeds", "1", "--modes", "2",
                 "--out", str(out), "--no-figures", *GRID]) == 0
    with open(out / "enob_distribution.csv", newline="") as f:
        dist = {(r["kind"], r["run_id"]): r for r in csv.DictReader(f)}
    plain = tmp_path / "p"
    assert main(["noise", str(root), "--select", "best", "--rank-by", "max_val_acc",
                 "--out", str(plain), "--no-figures", *GRID]) == 0
    for e in json.loads((plain / "noise_summary.json").read_text())["curves"]:
        row = dist[(e["kind"], e["run_id"])]
        assert float(row["clean_val_acc"]) == pytest.approx(e["clean_val_acc"])
        want = e["near_ideal"]["val"]["bits"]
        got = float(row["near_ideal_bits"]) if row["near_ideal_bits"] else math.nan
        assert (math.isnan(got) and want is None) or got == pytest.approx(want)


def test_distribution_needs_a_well_trained_network(study, tmp_path, capsys):
    root, _ = study
    bad = tmp_path / "bad"
    rec = _record(ClassicalSpec(1, 1), 0, 0.5, None)
    write_record(bad, rec)
    assert main(["noise", str(bad), "--distribution", *GRID]) == 2
    assert "no well-trained network" in capsys.readouterr().err
    assert main(["noise", str(root), "--distribution", "--noise-seeds", "0", *GRID]) == 2


def test_summarize_counts_unreached_curves_without_averaging_them(tmp_path):
    rows = [{"kind": "hybrid", "group": "all", "run_id": r, "noise_seed": s,
             "near_ideal_bits": b}
            for r, s, b in (("a", 0, 6.0), ("a", 1, 7.0), ("b", 0, 8.0), ("b", 1, math.nan))]
    rows += [{"kind": "hybrid", "group": "kerr", "run_id": "a", "noise_seed": 0,
              "near_ideal_bits": 5.0}]
    s = {(r["kind"], r["group"]): r for r in summarize(rows)}
    h = s[("hybrid", "all")]
    assert (h["networks"], h["noise_seeds"], h["curves"], h["reached"]) == (2, 2, 4, 3)
    assert h["mean"] == pytest.approx(7.0) and h["sd"] == pytest.approx(1.0)
    assert (h["median"], h["min"], h["max"], h["paper"]) == (7.0, 6.0, 8.0, 6.3)
    assert math.isnan(s[("hybrid", "kerr")]["sd"]) and s[("hybrid", "kerr")]["paper"] == 6.0
    res = plot_distribution(rows, tmp_path / "fig")
    assert res["violins"] == 1  # kerr has a single value: points, no violin
    assert "paper (one network)" in res["paths"][1].read_text()


def test_a_bundle_gets_a_noise_folder_the_report_finds(study, tmp_path, monkeypatch, capsys):
    """On a records bundle NAME.jsonl.gz the results go to ./NAME-noise (not under the file),
    and ``hybridcv report NAME.jsonl.gz`` includes them."""
    from hybridcv.records import load_records, write_bundle

    root, _ = study
    bundle = write_bundle(tmp_path / "tiny.jsonl.gz", load_records(root))
    monkeypatch.chdir(tmp_path)
    assert main(["noise", str(bundle), "--distribution", "--noise-seeds", "1", "--no-figures",
                 *GRID]) == 0
    assert (tmp_path / "tiny-noise" / "enob_distribution.json").is_file()
    capsys.readouterr()
    assert main(["report", str(bundle), "--no-fig2"]) == 0
    assert "included: enob_distribution" in capsys.readouterr().out
    html = (tmp_path / "tiny-report" / "report.html").read_text()
    assert "Near-ideal ENOB over networks and noise seeds" in html
    assert "hybridcv 0." in html[html.index("<footer>"):]
