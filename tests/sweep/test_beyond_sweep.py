"""Beyond-the-paper options ([beyond] / --loss, --shots, ...) in studies: validation, run ids,
and records that carry them."""

from __future__ import annotations

import pytest

from conftest import assert_golden
from hybridcv.cli.app import main
from hybridcv.records import load_records
from hybridcv.sweep.study_file import study_from_dict

BASE = {"name": "b", "train": {"epochs": 1},
        "group": [{"kind": "hybrid", "modes": [1], "layers": [1], "cutoffs": [3], "seeds": 1,
                   "a_max": 0.2},
                  {"kind": "classical", "modes": [1], "layers": [1], "seeds": 1}]}


def test_beyond_changes_hybrid_run_ids_only_where_it_applies():
    plain = study_from_dict(BASE)
    lossy = study_from_dict({**BASE, "beyond": {"loss": 0.8}})
    noisy = study_from_dict({**BASE, "beyond": {"train_noise_bits": 6}})
    p, lo, no = ([r.run_id for r in s.runs()] for s in (plain, lossy, noisy))
    assert lo[0] != p[0] and lo[1] == p[1]  # loss acts on the hybrid only
    assert no[0] != p[0] and no[1] != p[1]  # weight noise on both kinds
    assert plain.with_physics(loss=None).runs() == plain.runs()
    assert lossy.to_dict()["beyond"] == {"loss": 0.8}


@pytest.mark.parametrize("beyond,match", [({"loss": 1.5}, "1.5"), ({"shots": 0}, "shots"),
                                          ({"photons": 3}, "photons"),
                                          ({"train_noise_bits": -1}, "train_noise_bits")])
def test_bad_beyond_table(beyond, match):
    with pytest.raises((ValueError, TypeError), match=match):
        study_from_dict({**BASE, "beyond": beyond})


def test_sweep_run_with_loss_flag_writes_options(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path / "cache"))
    toml = tmp_path / "b.toml"
    toml.write_text('name = "b"\n[train]\nepochs = 1\n[[group]]\nkind = "hybrid"\nmodes = [1]\n'
                    'layers = [1]\ncutoffs = [3]\nseeds = 1\na_max = 0.2\n')
    out = tmp_path / "study"
    assert main(["sweep", "run", str(toml), "--output", str(out), "--loss", "0.7",
                 "--no-compile-cache"]) == 0
    (rec,) = load_records(out)
    assert rec["options"] == {"loss": 0.7}
    assert_golden([rec], expect=1)
