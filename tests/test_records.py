"""Run records: the version-2 schema, reading version-1 records (tests/data/records_v1, written
before issue 12), run ids, record -> network, and folders of old records that still report."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import DATA
from hybridcv.cli.app import main
from hybridcv.data import load_dataset
from hybridcv.models.spec import ClassicalSpec, HybridSpec
from hybridcv.records import (
    load_records,
    read_record,
    record_network,
    record_run_id,
    run_id,
    tree_from_lists,
    tree_to_lists,
    upgrade,
)
from hybridcv.sweep.executors import read_manifest
from hybridcv.sweep.worker import missing
from hybridcv.train.predict import predict_probs

V1 = DATA / "records_v1"


@pytest.fixture
def v1_folder(tmp_path):
    """A copy of the version-1 study folder (commands write into it)."""
    return shutil.copytree(V1, tmp_path / "v1")


def test_version_1_records_load_upgraded_with_unchanged_ids():
    recs = {r["run_id"]: r for r in load_records(V1)}
    assert len(recs) == 4
    for rid, r in recs.items():
        raw = json.loads((V1 / "runs" / f"{rid}.json").read_text())
        assert raw["record_version"] == 1 == r["record_version"]
        assert record_run_id(r) == rid  # ids are the same in both versions
        assert "options" in r and r["options"] == raw.get("options", {})
    by_kind = {(r["spec"]["kind"], r["options"].get("loss")): r for r in recs.values()}
    assert by_kind[("hybrid", 0.9)]["options"] == {"loss": 0.9, "shots": 5}
    assert by_kind[("hybrid", None)]["n_params"] == HybridSpec(1, 1, 3).n_params == 60
    assert by_kind[("classical", None)]["n_params"] == ClassicalSpec(1, 1).n_params == 69


def test_version_1_upgrade_fixes_the_parameter_count_of_other_widths():
    raws = [json.loads(p.read_text()) for p in (V1 / "runs").glob("*.json")]
    hybrid = next(r for r in raws if r["spec"]["kind"] == "hybrid")
    raw = {**hybrid, "spec": {**hybrid["spec"], "n_in": 3, "n_out": 2}, "n_params": 60}
    # version 1 counted 5M(8 + 1) + L(7M) + 4(M + 1) = 60 whatever the widths
    assert upgrade(raw)["n_params"] == 5 * 4 + 7 + 2 * 2 == 31
    v2 = {**raw, "n_params": 12345, "record_version": 2}
    assert upgrade(v2)["n_params"] == 12345  # version 2 is taken as written


def test_unreadable_records_name_the_file(tmp_path):
    newer = json.loads(next((V1 / "runs").glob("*.json")).read_text())
    newer["record_version"] = 99
    p = tmp_path / "newer.json"
    p.write_text(json.dumps(newer))
    with pytest.raises(ValueError, match=r"newer.json.*record_version 99"):
        read_record(p)
    bad = tmp_path / "bad.json"
    bad.write_text('{"spec": ')
    with pytest.raises(ValueError, match=r"bad.json.*not valid JSON"):
        read_record(bad)
    with pytest.raises(ValueError, match="not a run record"):
        upgrade({"spec": {}}, where="x")


def test_record_network_and_predictions_of_version_1_records():
    recs = load_records(V1)
    lossy = next(r for r in recs if r["options"].get("shots"))
    spec, params, a_max = record_network(lossy)
    assert isinstance(spec, HybridSpec) and a_max == 0.2
    assert params["cv"]["r"].dtype == np.float32 and params["cv"]["r"].shape == (1, 1)
    x = load_dataset().x_val[:20]
    again = predict_probs(lossy, x)
    np.testing.assert_array_equal(predict_probs(lossy, x), again)  # fixed shot key
    plain = next(r for r in recs if r["spec"]["kind"] == "hybrid" and not r["options"])
    p0 = predict_probs(plain, x, which="initial_params")
    assert p0.shape == (20, 4) and np.allclose(p0.sum(-1), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="which"):
        record_network(plain, which="final")


def test_a_version_1_study_folder_still_reports_and_resumes(v1_folder, capsys):
    study = read_manifest(v1_folder)
    assert all(missing(v1_folder, t) == [] for t in study.tasks())  # nothing to retrain
    assert main(["sweep", "status", str(v1_folder)]) == 0
    out = capsys.readouterr().out
    assert "3 runs, 3 done, 0 pending, 0 failed" in out and "1 further record(s)" in out
    assert main(["sweep", "collect", str(v1_folder), "--format", "csv"]) == 0
    assert "4 runs" in capsys.readouterr().out
    assert main(["report", str(v1_folder)]) == 0
    assert (v1_folder / "report" / "report.html").exists()


def test_tree_lists_round_trip_and_run_id_stability():
    tree = {"b": {"kernel": np.ones((2, 3), np.float32)}, "a": [np.zeros(2)]}
    lists = tree_to_lists(tree)
    assert list(lists) == ["a", "b"]  # sorted, as JAX flattens dicts
    back = tree_from_lists(lists)
    np.testing.assert_array_equal(back["b"]["kernel"], tree["b"]["kernel"])
    spec = {"kind": "classical", "modes": 1, "layers": 1}
    assert run_id(spec, {"epochs": 1}, 0) == run_id(spec, {"epochs": 1}, 0, {})
    assert run_id(spec, {"epochs": 1}, 0) != run_id(spec, {"epochs": 1}, 0, {"loss": 0.5})


def test_select_hybrid_picks_one_and_lists_the_matches():
    from hybridcv.records import select_hybrid

    def rec(rid, seed, modes, cutoff, kind="hybrid"):
        spec = {"kind": kind, "modes": modes, "layers": 1}
        if kind == "hybrid":
            spec["cutoff"] = cutoff
        return {"run_id": rid, "seed": seed, "spec": spec}

    recs = [rec("a", 0, 2, 5), rec("b", 0, 2, 11), rec("c", 1, 2, 11), rec("d", 0, 3, 5),
            rec("e", 0, 2, None, "classical")]
    assert select_hybrid(recs, "S", seed=0, modes=2, cutoff=11)["run_id"] == "b"
    assert select_hybrid(recs, "S", run_id="d")["run_id"] == "d"
    with pytest.raises(ValueError, match=r"3 hybrid runs in 'S' match; .*a \(M2 L1 c5 seed 0\), "
                                         r"b \(M2 L1 c11 seed 0\), d \(M3 L1 c5 seed 0\)$"):
        select_hybrid(recs, "S", seed=0)  # the three matches listed, not every run
    with pytest.raises(ValueError, match=r"no hybrid run in 'S' matches the selection; hybrid "
                                         r"runs there: a "):
        select_hybrid(recs, "S", seed=7)
    with pytest.raises(ValueError, match=r"no hybrid run in 'S' \(only hybrid networks"):
        select_hybrid(recs[-1:], "S")
