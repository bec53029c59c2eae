"""The study figures (Fig. 1d, 3a-c) and ``hybridcv report``: files exist, violins are counted."""

from __future__ import annotations

import base64
import re

import numpy as np
import pandas as pd
import pytest

from hybridcv.analysis.report import write_report
from hybridcv.analysis.study_figures import fig1d, fig3a, fig3b, fig3c
from hybridcv.cli.main import main
from hybridcv.models.counting import count_parameters


@pytest.fixture
def table() -> pd.DataFrame:
    """Fake runs: hybrid M=2-3 x L=1-2 (3 cutoffs for 120), classical M=1-3 x L=1-2."""
    rng = np.random.default_rng(1)
    rows = []
    for kind, modes in (("hybrid", (2, 3)), ("classical", (1, 2, 3))):
        for m in modes:
            for layer in (1, 2):
                cutoffs = (5, 8, 11) if (kind, m, layer) == ("hybrid", 2, 1) else (5,)
                for c in cutoffs:
                    for seed in range(4):
                        acc = float(rng.choice([0.25, 0.6, 0.8, 0.85, 0.9]))
                        rows.append({"kind": kind, "modes": m, "layers": layer,
                                     "n_params": count_parameters(kind, m, layer),
                                     "cutoff": c if kind == "hybrid" else None, "seed": seed,
                                     "max_val_acc": acc, "final_val_acc": acc - 0.01,
                                     "run_id": f"{kind}-{m}-{layer}-{c}-{seed}"})
    return pd.DataFrame(rows)


def assert_files(paths):
    png, svg = paths
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert "<svg" in svg.read_text()


def n_violin_paths(svg_text: str) -> int:
    return len(re.findall(r'id="(?:FillBetween)?PolyCollection_\d+"', svg_text))


def test_fig1d_needs_no_training(tmp_path):
    res = fig1d(tmp_path)
    assert res["lines"] == 6  # L = 1, 3, 5 for both kinds
    assert_files(res["paths"])


def test_fig3a_two_violins(table, tmp_path):
    res = fig3a(table, tmp_path)
    assert res["violins"] == 2
    assert_files(res["paths"])
    # the SVG holds exactly the two violin bodies as (FillBetween)PolyCollections (bands are
    # patches)
    assert n_violin_paths(res["paths"][1].read_text()) == 2
    only_hybrid = fig3a(table[table["kind"] == "hybrid"], tmp_path, name="fig3a-h")
    assert only_hybrid["violins"] == 1


def test_fig3b_one_bar_per_size(table, tmp_path):
    res = fig3b(table, tmp_path)
    assert res["bars"] == 4 + 6
    assert_files(res["paths"])


def test_fig3c_one_violin_per_size(table, tmp_path):
    res = fig3c(table, tmp_path)
    n_sizes = table.groupby(["kind", "n_params"]).ngroups
    assert res["violins"] == n_sizes == 10
    assert_files(res["paths"])
    assert n_violin_paths(res["paths"][1].read_text()) == 10


def test_write_report(table, tmp_path):
    res = write_report(table, tmp_path, title="fake study")
    html = res["html"].read_text()
    assert html.count("data:image/png;base64,") == 4
    for blob in re.findall(r"base64,([A-Za-z0-9+/=]+)", html):
        assert base64.b64decode(blob)[:4] == b"\x89PNG"
    assert "fake study" in html and "<table>" in html
    assert "src=\"http" not in html and "<link" not in html  # self-contained
    md = (tmp_path / "stats.md").read_text()
    assert md.count("\n") == 2 + 10
    stats = pd.read_csv(tmp_path / "stats.csv")
    assert len(stats) == 10 and set(stats["kind"]) == {"hybrid", "classical"}
    assert stats.loc[(stats["kind"] == "hybrid") & (stats["n_params"] == 120), "runs"].item() == 12
    for name in ("fig1d", "fig3a", "fig3b", "fig3c"):
        assert (tmp_path / f"{name}.png").exists() and (tmp_path / f"{name}.svg").exists()


def test_report_cli_on_a_study_folder(tmp_path, monkeypatch, capsys):
    """A study folder made without training (fake records through the real executor)."""
    import hybridcv.train.run as run_mod
    from hybridcv.sweep.executors import run_study
    from hybridcv.sweep.study_file import load_study

    def fake(spec, config, seeds, **_):
        from hybridcv.records import record_run_id

        recs = []
        for s in seeds:
            rec = {"spec": spec.to_dict(), "train_config": config.to_dict(), "seed": s,
                   "n_params": spec.n_params, "metrics": {}, "max_val_acc": 0.7 + 0.1 * s,
                   "final_val_acc": 0.7, "final_train_acc": 0.7, "argmax_val_epoch": 1,
                   "min_trace": 1.0, "wall_time_s": 0.0, "ensemble_size": len(seeds)}
            rec["run_id"] = record_run_id(rec)
            recs.append(rec)
        return recs

    monkeypatch.setattr(run_mod, "train_records", fake)
    assert run_study(load_study("smoke"), tmp_path, progress=False).ok
    assert main(["report", str(tmp_path)]) == 0
    assert "6 runs -> " in capsys.readouterr().out
    html = (tmp_path / "report" / "report.html").read_text()
    assert "hybridcv study &#x27;smoke&#x27;" in html and "6 of 6 runs done" in html
    stats = pd.read_csv(tmp_path / "report" / "stats.csv")
    assert list(stats["n_params"]) == [120, 69, 124]
    assert list(stats["share_well_trained"]) == [0.5, 0.5, 0.5]  # seeds 0, 1: 0.7, 0.8
    assert main(["report", str(tmp_path / "nothing")]) == 2
