"""The study figures (Fig. 1d, 3a-c) and ``hybridcv report``: files exist, violins are counted."""

from __future__ import annotations

import base64
import re

import numpy as np
import pandas as pd
import pytest

from hybridcv.analysis.report import write_report
from hybridcv.analysis.study_figures import fig1d, fig3a, fig3b, fig3c
from hybridcv.cli.app import main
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
    tables = (tmp_path / "tables.md").read_text()  # every table of the page, in Markdown
    assert tables.startswith("# fake study\n")
    for caption in ("All sizes, per kind", "Hybrid against classical, every size pooled",
                    "Per parameter count, pooled over cutoffs"):
        assert f"**{caption}**\n\n| " in tables
    assert tables.count("\n| hybrid | 120 |") >= 1
    stats = pd.read_csv(tmp_path / "stats.csv")
    assert len(stats) == 10 and set(stats["kind"]) == {"hybrid", "classical"}
    assert stats.loc[(stats["kind"] == "hybrid") & (stats["n_params"] == 120), "runs"].item() == 12
    for name in ("fig1d", "fig3a", "fig3b", "fig3c"):
        assert (tmp_path / f"{name}.png").exists() and (tmp_path / f"{name}.svg").exists()


def test_report_cli_on_a_study_folder(tmp_path, monkeypatch, capsys):
    """A study folder made without training (fake records through the real executor)."""
    from fakes import patch_training
    from hybridcv.sweep.executors import run_study
    from hybridcv.sweep.study_file import load_study

    def fake(run, seeds, **_):
        from hybridcv.records import record_run_id

        spec, config = run.spec, run.training
        recs = []
        for s in seeds:
            rec = {"spec": spec.to_dict(), "train_config": config.to_dict(), "seed": s,
                   "n_params": spec.n_params, "metrics": {}, "max_val_acc": 0.7 + 0.1 * s,
                   "final_val_acc": 0.7, "final_train_acc": 0.7, "argmax_val_epoch": 1,
                   "min_trace": 1.0, "wall_time_s": 0.0, "ensemble_size": len(seeds)}
            rec["run_id"] = record_run_id(rec)
            recs.append(rec)
        return recs

    patch_training(monkeypatch, fake)
    assert run_study(load_study("smoke"), tmp_path, progress=False).ok
    assert main(["report", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "6 runs -> " in printed
    assert printed.startswith("| network | parameters | sizes (M, L) | runs |")  # the table
    html = (tmp_path / "report" / "report.html").read_text()
    assert "hybridcv study &#x27;smoke&#x27;" in html and "6 of 6 runs done" in html
    stats = pd.read_csv(tmp_path / "report" / "stats.csv")
    assert list(stats["n_params"]) == [120, 69, 124]
    assert list(stats["share_well_trained"]) == [0.5, 0.5, 0.5]  # seeds 0, 1: 0.7, 0.8
    assert main(["report", str(tmp_path / "nothing")]) == 2


# ---- issue 14 point 9 / issue 15 item 3: readable figures, one colour per kind ---------------
def _paper_sizes_table() -> pd.DataFrame:
    """Every size of the paper's study (hybrid M = 2-4, classical M = 1-5, L = 1-5), 3 runs each."""
    rows = []
    for kind, modes in (("hybrid", (2, 3, 4)), ("classical", (1, 2, 3, 4, 5))):
        for m in modes:
            for layer in range(1, 6):
                for seed in range(3):
                    acc = 0.6 + 0.1 * seed
                    rows.append({"kind": kind, "modes": m, "layers": layer,
                                 "n_params": count_parameters(kind, m, layer),
                                 "cutoff": 5 if kind == "hybrid" else None, "seed": seed,
                                 "max_val_acc": acc, "final_val_acc": acc,
                                 "run_id": f"{kind}{m}{layer}-{seed}"})
    return pd.DataFrame(rows)


def test_fig3c_no_two_violins_overlap_at_the_paper_sizes(tmp_path):
    table = _paper_sizes_table()
    res = fig3c(table, tmp_path)
    pos, w = res["positions"], res["width"]
    xs = sorted(pos.values())
    assert len(xs) == table.groupby(["kind", "n_params"]).ngroups
    assert min(b - a for a, b in zip(xs, xs[1:], strict=False)) >= w  # bodies never touch
    # the pairs the issue names, each a hybrid and a classical size, are side by side, apart
    for h, c in ((120, 124), (181, 184), (192, 193), (313, 316)):
        kinds = {k for k, n in pos if n in (h, c)}
        assert kinds == {"hybrid", "classical"}, (h, c)
        ph = [x for (k, n), x in pos.items() if n in (h, c) and k == "hybrid"]
        pc = [x for (k, n), x in pos.items() if n in (h, c) and k == "classical"]
        assert abs(ph[0] - pc[0]) >= w


def test_fig3b_zero_bars_name_their_kind(tmp_path):
    table = _paper_sizes_table()
    table.loc[(table["kind"] == "hybrid") & (table["n_params"] == 120), "max_val_acc"] = 0.9
    res = fig3b(table, tmp_path)
    assert ("hybrid", 120) in res["zeros"]
    svg = res["paths"][1].read_text()
    assert "no net of that size at or below 0.72" in svg  # the legend explains the 0


def test_fig3a_marks_networks_a_and_b(table, tmp_path):
    res = fig3a(table, tmp_path)
    a, b = res["markers"]["A"], res["markers"]["B"]
    # network A: the exemplary (upper-median) run among the 120-parameter hybrids at cutoff 11
    h11 = table[(table["kind"] == "hybrid") & (table["n_params"] == 120) & (table["cutoff"] == 11)]
    order = h11.sort_values(["max_val_acc", "seed"])
    assert a["cutoff"] == 11 and a["seed"] == int(order.iloc[len(order) // 2]["seed"])
    assert b["cutoff"] is None and b["acc"] > 0
    svg = res["paths"][1].read_text()
    assert "network A (seed" in svg and "network B (seed" in svg


def test_fig1d_has_the_layer_inset(tmp_path):
    res = fig1d(tmp_path)
    # M = 2: input 5*2*9 = 90, CV 18 per layer, output 4*3 = 12
    assert res["inset"] == {"input": [90] * 5, "cv": [18, 36, 54, 72, 90], "output": [12] * 5}
    assert "CV layers" in res["paths"][1].read_text()


def test_one_colour_per_kind_in_every_figure(table, tmp_path):
    """The hybrid's colour is the same in Fig. 3, Fig. 2e, Fig. 4 and the cutoff study."""
    from hybridcv.analysis import noise_figures, study_figures, training_figures
    from hybridcv.analysis.style import KIND_COLORS

    assert study_figures.COLORS is KIND_COLORS
    assert training_figures.KIND_COLORS is KIND_COLORS
    # Fig. 4a from fake curves: the curve colours are the kind colours
    from hybridcv.noise.curves import RobustnessCurve

    bits = np.array([1.0, 2.0, 3.0, 4.0])
    acc = np.array([[0.3, 0.35], [0.5, 0.55], [0.8, 0.8], [0.85, 0.85]])
    curves = [RobustnessCurve(bits, acc, acc, 0.86, 0.86, "all", k, meta={"n_params": n})
              for k, n in (("hybrid", 120), ("classical", 124))]
    paths = noise_figures.plot_fig4a(curves, tmp_path)
    svg = next(p for p in paths if p.suffix == ".svg").read_text().lower()
    for color in KIND_COLORS.values():
        assert f"stroke: {color}" in svg
    assert "#1f77b4" not in svg  # matplotlib's default blue, the old Fig. 4 hybrid


def _legend_styles(monkeypatch) -> list:
    """Patch Figure.savefig to keep, per saved figure, the legend's (label, line style) pairs."""
    from matplotlib.figure import Figure

    seen: list = []
    real = Figure.savefig

    def spy(self, *a, **k):
        leg = self.axes[0].get_legend()
        seen.append([(t.get_text(), getattr(h, "get_linestyle", lambda: None)())
                     for t, h in zip(leg.get_texts(), leg.legend_handles, strict=True)])
        return real(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", spy)
    return seen


def test_fig4_legend_explains_the_near_ideal_verticals(tmp_path, monkeypatch):
    from hybridcv.analysis.noise_figures import plot_fig4a, plot_fig4b
    from hybridcv.noise.curves import RobustnessCurve

    seen = _legend_styles(monkeypatch)

    bits = np.array([1.0, 2.0, 3.0, 4.0])
    acc = np.array([[0.3, 0.35], [0.5, 0.55], [0.8, 0.8], [0.85, 0.85]])
    curves = [RobustnessCurve(bits, acc, acc, 0.86, 0.86, "all", "hybrid"),
              RobustnessCurve(bits, acc, acc, 0.86, 0.86, "all", "classical")]
    plot_fig4a(curves, tmp_path)
    entries = seen[-1]
    # one legend entry per dash-dot vertical, saying where it stands
    verticals = [t for t, ls in entries if ls == "-."]
    assert len(verticals) == 2 and all(": near ideal at 2." in t for t in verticals)
    assert any("near-ideal threshold" in t and ls == ":" for t, ls in entries)
    assert any("state of the art" in t for t, _ in entries)
    per_gate = [RobustnessCurve(bits, acc, acc, 0.86, 0.86, g, "hybrid")
                for g in ("displacement", "squeezing", "kerr", "interferometer")]
    plot_fig4b(per_gate, tmp_path)
    assert len([t for t, ls in seen[-1] if ls == "-."]) == 4


def test_fig2a_inset_zooms_into_one_predicted_class(tmp_path):
    from hybridcv.analysis.training_figures import activation_panels, inset_class

    rng = np.random.default_rng(0)
    probs = 0.5 * rng.dirichlet(np.ones(4), 200) + 0.125  # every activation <= 0.625
    probs[7] = [0.05, 0.05, 0.85, 0.05]  # the peak: predicted class 3 (1-based)
    y = rng.integers(0, 4, 200)
    assert inset_class(probs) == 2
    paths = activation_panels([("untrained A", probs, y), ("untrained B", probs, y)],
                              tmp_path / "act")
    svg = paths[1].read_text()
    n3 = int((probs.argmax(1) == 2).sum())
    assert f"predicted class 3: {n3} samples, peak 0.85" in svg
    assert svg.count("samples, peak") == 1  # only Fig. 2a (the first panel) has it


def test_gate_group_colours_are_never_a_kind_colour():
    from matplotlib.colors import to_rgb

    from hybridcv.analysis.style import GROUP_COLORS, KIND_COLORS

    for group, c in GROUP_COLORS.items():
        if group == "all":
            continue
        for kc in KIND_COLORS.values():
            dist = sum((a - b) ** 2 for a, b in zip(to_rgb(c), to_rgb(kc), strict=True)) ** 0.5
            assert dist > 0.25, (group, c, kc)


def test_fig2_at_an_epoch_the_run_lacks_writes_nothing(tmp_path):
    """`report --epoch 99` wrote the accuracy curves, then failed on the panels: now the epoch
    is refused before any figure is written."""
    from fakes import network_record
    from hybridcv.analysis.network_figures import fig2
    from hybridcv.models.spec import HybridSpec

    rec = network_record(HybridSpec(modes=1, layers=1, cutoff=3), 0, 0.8, 0.2)
    with pytest.raises(ValueError, match="not 99"):
        fig2([("A", [rec])], tmp_path / "out", epoch=99)
    assert not (tmp_path / "out").exists()
