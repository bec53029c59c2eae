"""report.html a researcher would send: human column names, blank empty cells, significance,
per-cutoff and pooled tables, compare and noise results, a "how this was made" footer."""

from __future__ import annotations

import json
import re
from html import unescape

import pandas as pd
import pytest

from hybridcv.analysis.report import write_report
from hybridcv.analysis.report_tables import p_value
from hybridcv.models.counting import count_parameters


def _table() -> pd.DataFrame:
    """Hybrid 120 at cutoffs 5 and 11, hybrid 138; classical 124, 69 (one poorly trained run)."""
    rows = []

    def add(kind, m, l, accs, cutoff=None):
        for i, a in enumerate(accs):
            rows.append({"kind": kind, "modes": m, "layers": l,
                         "n_params": count_parameters(kind, m, l), "cutoff": cutoff, "seed": i,
                         "max_val_acc": a, "final_val_acc": a,
                         "run_id": f"{kind}{m}{l}{cutoff}-{i}"})

    add("hybrid", 2, 1, [0.85, 0.86, 0.84, 0.80], 5)
    add("hybrid", 2, 1, [0.88, 0.87, 0.89, 0.70], 11)
    add("hybrid", 2, 2, [0.83, 0.82], 5)
    add("classical", 2, 1, [0.78, 0.79, 0.60, 0.25, 0.76, 0.50])
    add("classical", 1, 1, [0.50])
    return pd.DataFrame(rows)


def _tables(html: str) -> list[tuple[list[str], list[list[str]]]]:
    out = []
    for t in re.findall(r"<table>(.*?)</table>", html, re.S):
        head = [unescape(h) for h in re.findall(r"<th>(.*?)</th>", t)]
        rows = [[unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r)]
                for r in re.findall(r"<tr>(.*?)</tr>", t)]
        out.append((head, [r for r in rows if r]))
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    res = write_report(_table(), out, title="fake")
    return res, res["html"].read_text()


def test_human_column_names_and_blank_cells(report):
    _, html = report
    visible = re.sub(r'src="data:image/png;base64,[^"]+"', "", html)
    for raw in ("share_well_trained", "mean_well", "sd_well", "n_params", "ci_low"):
        assert raw not in visible
    for word in ("None", "nan", "NaN", "<NA>"):
        assert f">{word}<" not in visible and f"{word} ±" not in visible
    heads = [h for h, _ in _tables(html)]
    assert ["network", "parameters", "sizes (M, L)", "runs", "well trained (> 0.72)",
            "poorly trained", "failed (≤ 0.30)", "well-trained accuracy, mean ± sd",
            "95 % CI of the mean"] in heads
    # classical 69: one poorly trained run, so no mean and no interval: blank cells
    pooled = next(rows for h, rows in _tables(html) if h[:3] == ["network", "parameters",
                                                                 "sizes (M, L)"])
    row69 = next(r for r in pooled if r[1] == "69")
    assert row69[-2:] == ["", ""]


def test_per_cutoff_and_pooled_tables(report):
    res, html = report
    pooled = res["stats"].set_index(["kind", "n_params"])
    assert pooled.loc[("hybrid", 120), "runs"] == 8  # cutoffs 5 and 11 together
    per = res["stats_per_cutoff"]
    h120 = per[(per["kind"] == "hybrid") & (per["n_params"] == 120)]
    assert sorted(int(c) for c in h120["cutoff"]) == [5, 11]
    assert list(h120["runs"]) == [4, 4]
    assert "Per cutoff: the hybrids at cutoffs 5, 11" in html
    assert "Pooled over cutoffs" in html
    m = res["matched_per_cutoff"]
    assert [int(c) for c in m["cutoff"]] == [5, 11]


def test_significance_columns(report):
    from scipy import stats as sps

    res, html = report
    m = res["matched"].iloc[0]
    h = [0.85, 0.86, 0.84, 0.80, 0.88, 0.87, 0.89]
    c = [0.78, 0.79, 0.76]
    assert m["welch_p"] == pytest.approx(sps.ttest_ind(h, c, equal_var=False).pvalue)
    assert m["fisher_p"] == pytest.approx(sps.fisher_exact([[7, 1], [3, 3]]).pvalue)
    heads = [h for h, _ in _tables(html)]
    assert any("Welch p (means)" in h and "Fisher p (shares)" in h for h in heads)
    assert "Fisher exact, two-sided" in html and "Welch t, two-sided" in html
    assert res["tests"]["hybrid_well"] == 9 and res["tests"]["classical_well"] == 3
    assert (res["html"].parent / "tests.csv").exists()


def test_p_value_format():
    assert p_value(0.0004) == "< 0.001 *" and p_value(0.049) == "0.049 *"
    assert p_value(0.2) == "0.200" and p_value(float("nan")) == "" and p_value(None) == ""


def test_footer_says_how_it_was_made(report):
    _, html = report
    foot = html[html.index("<footer>"):]
    assert "How this was made" in foot
    assert re.search(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", foot)
    for lib in ("hybridcv", "jax", "numpy", "scipy", "matplotlib", "python"):
        assert f"{lib} " in foot


def _write_extras(folder):
    """compare.json and a noise folder as 'hybridcv compare' and 'hybridcv noise' write them."""
    from matplotlib.figure import Figure

    def png(path):
        fig = Figure(figsize=(2, 1))
        fig.add_subplot().plot([0, 1], [0, 1])
        fig.savefig(path)

    compare = {"networks": {"A: hybrid M=2 L=1 D=11": {
        "n_params": 120, "runs": 10, "max_val_acc_mean": 0.8, "max_val_acc_sd": 0.05,
        "well_trained_mean": 0.84, "well_trained_sd": 0.02, "share_above_threshold": 0.9,
        "share_below_threshold": 0.1, "share_failed": 0.0, "best_max_val_acc": 0.87,
        "wall_time_s": 100.0}, "B: classical 8-10-2-4": {
        "n_params": 124, "runs": 10, "max_val_acc_mean": 0.7, "max_val_acc_sd": 0.1,
        "well_trained_mean": None, "well_trained_sd": None, "share_above_threshold": 0.0,
        "share_below_threshold": 1.0, "share_failed": 0.1, "best_max_val_acc": 0.71,
        "wall_time_s": 10.0}}, "svm": {"val_accuracy": 0.74, "train_accuracy": 0.743},
        "epochs": 200, "seeds": list(range(10))}
    (folder / "compare.json").write_text(json.dumps(compare))
    png(folder / "accuracy_curves.png")
    png(folder / "activations.png")
    noise = folder / "noise"
    noise.mkdir()
    summary = {"settings": {"draws": 10, "seed": 0, "common_noise": True,
                            "near_ideal_fraction": 0.9},
               "curves": [{"figure": "4a", "kind": "hybrid", "group": "all", "n_params": 120,
                           "selection": "median", "seed": 6, "clean_val_acc": 0.81,
                           "near_ideal": {"val": {"bits": 6.26, "sd": 0.4, "low": 5.9,
                                                  "high": 6.7}},
                           "paper_near_ideal_bits": 6.3},
                          {"figure": "4a", "kind": "classical", "group": "all", "n_params": 124,
                           "selection": "median", "seed": 2, "clean_val_acc": 0.7,
                           "near_ideal": {"val": {"bits": None, "sd": None, "low": None,
                                                  "high": None}},
                           "paper_near_ideal_bits": 5.5}]}
    (noise / "noise_summary.json").write_text(json.dumps(summary))
    png(noise / "fig4a_enob.png")
    (noise / "enob_distribution.json").write_text(json.dumps(
        {"settings": {"noise_seeds": 3, "draws": 10},
         "summary": [{"kind": "hybrid", "group": "all", "networks": 9, "noise_seeds": 3,
                      "curves": 27, "reached": 26, "mean": 7.1, "sd": 0.8, "median": 7.0,
                      "min": 5.9, "max": 9.2, "paper": 6.3}]}))
    png(noise / "fig4c_enob_distribution.png")


def _study_folder(tmp_path):
    from hybridcv.records import record_run_id, write_record
    from hybridcv.train import TrainConfig

    for r in _table().to_dict("records"):
        from hybridcv.models.spec import ClassicalSpec, HybridSpec

        spec = (HybridSpec(r["modes"], r["layers"], int(r["cutoff"])) if r["kind"] == "hybrid"
                else ClassicalSpec(r["modes"], r["layers"]))
        rec = {"spec": spec.to_dict(), "train_config": TrainConfig(epochs=1).to_dict(),
               "seed": r["seed"] + (100 if r["cutoff"] == 11 else 0), "n_params": spec.n_params,
               "metrics": {}, "max_val_acc": r["max_val_acc"],
               "final_val_acc": r["max_val_acc"], "final_train_acc": r["max_val_acc"],
               "argmax_val_epoch": 1, "min_trace": 1.0, "wall_time_s": 0.0,
               "ensemble_size": 1, "device": "test cpu", "versions": {"hybridcv": "x.y"}}
        rec["run_id"] = record_run_id(rec)
        write_record(tmp_path, rec)
    return tmp_path


def test_report_cli_includes_compare_and_noise_results(tmp_path, capsys):
    from hybridcv.cli.app import main

    folder = _study_folder(tmp_path / "study")
    _write_extras(folder)
    assert main(["report", str(folder), "-o", str(tmp_path / "r")]) == 0
    assert "included: compare, noise, enob_distribution" in capsys.readouterr().out
    html = (tmp_path / "r" / "report.html").read_text()
    assert "Network A against network B" in html and "linear SVM (C = 1)" in html
    assert "6.26 bits" in html and "not reached" in html and "7.10 ± 0.80" in html
    assert html.count("data:image/png;base64,") == 4 + 2 + 1 + 1
    foot = html[html.index("<footer>"):]
    assert f"hybridcv report {folder}" in foot and "test cpu" in foot
    visible = re.sub(r'src="data:image/png;base64,[^"]+"', "", html)
    assert ">None<" not in visible and ">nan<" not in visible
    # explicit folders; a folder without results is an error naming it
    assert main(["report", str(folder), "-o", str(tmp_path / "r2"), "--noise",
                 str(tmp_path / "nothing")]) == 2
    assert "holds neither noise_summary.json" in capsys.readouterr().err


def test_report_draws_fig2_of_networks_a_and_b_from_the_runs(tmp_path, capsys, monkeypatch):
    """A bundle-like study with parameters: Fig. 2 (with the 2a inset) of the exemplary runs.
    (The predictions are faked: compiling a forward pass would dominate this file's time;
    tests/cli cover predict_probs.)"""
    import jax
    import numpy as np

    import hybridcv.train.predict as predict

    seen = []

    def fake(rec, x, which="params"):
        seen.append((rec["spec"]["kind"], rec["seed"], which))
        p = np.full((len(x), 4), 0.1)
        p[np.arange(len(x)), np.arange(len(x)) % 4] = 0.7
        return p

    monkeypatch.setattr(predict, "predict_probs", fake)

    from hybridcv.cli.app import main
    from hybridcv.models.network import init_params
    from hybridcv.models.spec import ClassicalSpec, HybridSpec
    from hybridcv.records import record_run_id, tree_to_lists, write_record
    from hybridcv.train import TrainConfig

    folder = tmp_path / "s"
    for spec, a_max in ((HybridSpec(2, 1, cutoff=5, a_max=0.3), 0.3), (ClassicalSpec(2, 1), None)):
        for seed, acc in enumerate((0.8, 0.6, 0.75)):
            p = tree_to_lists(init_params(spec, jax.random.PRNGKey(seed), a_max))
            rec = {"spec": spec.to_dict(), "train_config": TrainConfig(epochs=1).to_dict(),
                   "a_max": a_max, "n_params": spec.n_params, "seed": seed,
                   "metrics": {"train_acc": [0.25, acc], "val_acc": [0.25, acc],
                               "train_loss": [1.4, 1.3], "val_loss": [1.4, 1.3],
                               "min_trace": [1.0, 1.0]},
                   "max_val_acc": acc, "final_val_acc": acc, "final_train_acc": acc,
                   "argmax_val_epoch": 1, "min_trace": 1.0, "wall_time_s": 0.0,
                   "ensemble_size": 3, "initial_params": p, "params": p}
            rec["run_id"] = record_run_id(rec)
            write_record(folder, rec)
    assert main(["report", str(folder), "-o", str(tmp_path / "r")]) == 0
    assert "included: networks" in capsys.readouterr().out
    html = (tmp_path / "r" / "report.html").read_text()
    assert "Networks A and B (Fig. 2" in html and "A hybrid (cutoff 5): 3 runs" in html
    for stem in ("accuracy_curves", "activations"):
        assert (tmp_path / "r" / f"{stem}.svg").exists()
    assert "samples, peak" in (tmp_path / "r" / "activations.svg").read_text()  # the inset
    assert html.count("data:image/png;base64,") == 4 + 2
    # the exemplary runs: upper median of 0.6, 0.75, 0.8 -> seed 2 for both networks
    assert sorted(set(seen)) == [("classical", 2, "initial_params"), ("classical", 2, "params"),
                                 ("hybrid", 2, "initial_params"), ("hybrid", 2, "params")]
    assert main(["report", str(folder), "-o", str(tmp_path / "r2"), "--no-fig2"]) == 0
    assert "accuracy_curves" not in (tmp_path / "r2" / "report.html").read_text()


def test_footer_names_an_old_record_s_device_readably():
    from hybridcv.analysis.report_sections import footer_html

    foot = footer_html({"command": "c", "created": "d", "machine": None, "versions": {}},
                       {"device": "cpu:cpu", "versions": {"jax": "0.10"}})
    assert "on cpu;" in foot and "cpu:cpu" not in foot
