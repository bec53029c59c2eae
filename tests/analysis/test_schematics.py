"""Fig. 1a-c (`hybridcv figures`): drawn from the specs and the data, for any size."""

from __future__ import annotations

import json

from hybridcv.cli.app import main


def test_figures_of_networks_a_and_b(tmp_path):
    out = tmp_path / "f"
    assert main(["figures", "-o", str(out)]) == 0
    for name in ("fig1a", "fig1b", "fig1c"):
        assert (out / f"{name}.png").stat().st_size > 0 and (out / f"{name}.svg").is_file()
    s = json.loads((out / "figures.json").read_text())
    assert s["hybrid"]["n_params"] == 120 and s["classical"]["n_params"] == 124
    assert s["classical"]["widths"] == [8, 10, 2, 4]
    # dense, 3 encoding gates x 2 modes, U1, S x 2, U2, D x 2, K x 2, x-detection x 2, dense
    assert s["circuit_blocks"] == 18 and s["neurons_drawn"] == 24
    assert sorted(s["class_region_areas"]) == ["0", "1", "2", "3"]
    assert all(0 < a < 1 for a in s["class_region_areas"].values())


def test_any_size_and_bad_features(tmp_path):
    assert main(["figures", "--modes", "4", "--layers", "3", "--cutoff", "5", "-o",
                 str(tmp_path / "g")]) == 0
    s = json.loads((tmp_path / "g" / "figures.json").read_text())
    assert s["circuit_blocks"] == 2 + 3 * 4 + 3 * (2 + 3 * 4) + 4
    assert main(["figures", "--features", "0,9", "-o", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()
