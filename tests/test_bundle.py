"""Records bundles (*.jsonl.gz): one compact file per study that report, noise and export read
like the study folder (issue 16: the study shipped as data)."""

from __future__ import annotations

import gzip
import shutil

import numpy as np
import pytest

from conftest import DATA
from hybridcv.cli.app import main
from hybridcv.records import load_records, read_bundle, write_bundle

V1 = DATA / "records_v1"


def _leaves(tree):
    if isinstance(tree, dict):
        return [x for k in sorted(tree) for x in _leaves(tree[k])]
    if isinstance(tree, list):
        return [x for v in tree for x in _leaves(v)]
    return [tree]


@pytest.fixture
def study(tmp_path):
    """A copy of a small study folder (tests/data/records_v1: 3 study records + 1 lossy)."""
    return shutil.copytree(V1, tmp_path / "study")


def test_collect_records_round_trips_every_record(study, tmp_path):
    assert main(["sweep", "collect", str(study), "--format", "records", "-o",
                 str(tmp_path / "all")]) == 0
    path = tmp_path / "all.jsonl.gz"
    head, records = read_bundle(path)
    assert head["format"] == "hybridcv-records" and head["n_records"] == len(records)
    assert head["manifest"]["study"]["name"] and head["machine"]["cpus"] >= 1
    assert "hybridcv" in head["versions"] and head["command"].startswith("hybridcv sweep collect")
    folder = {r["run_id"]: r for r in load_records(study)}
    assert sorted(folder) == [r["run_id"] for r in records]
    for rec in records:
        want = folder[rec["run_id"]]
        assert rec["spec"] == want["spec"] and rec["seed"] == want["seed"]
        for key in ("params", "initial_params"):  # float32 values survive 9 digits exactly
            for a, b in zip(_leaves(rec[key]), _leaves(want[key]), strict=True):
                np.testing.assert_array_equal(np.float32(a), np.float32(b))
        for key, values in want["metrics"].items():
            np.testing.assert_array_equal(np.asarray(rec["metrics"][key], np.float32),
                                          np.asarray(values, np.float32))
    assert load_records(path) == records


def test_report_on_the_bundle_equals_the_report_on_the_folder(study, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "collect", str(study), "--format", "records", "-o", "all"]) == 0
    assert main(["report", str(study), "-o", "from-folder"]) == 0
    assert main(["report", "all.jsonl.gz"]) == 0  # default output: ./all-report
    for name in ("overall.csv", "stats.csv", "matched.csv"):
        assert (tmp_path / "all-report" / name).read_text() == (
            tmp_path / "from-folder" / name).read_text(), name


def test_a_truncated_or_foreign_bundle_is_named(tmp_path):
    path = tmp_path / "x.jsonl.gz"
    rec = {"spec": {"kind": "classical", "modes": 1, "layers": 1}, "metrics": {}, "run_id": "a"}
    write_bundle(path, [rec, dict(rec, run_id="b")])
    lines = gzip.decompress(path.read_bytes()).decode().splitlines()
    path.write_bytes(gzip.compress("\n".join(lines[:-1]).encode()))
    with pytest.raises(ValueError, match="header says 2 records.*holds 1"):
        read_bundle(path)
    path.write_bytes(gzip.compress(b'{"a": 1}\n'))
    with pytest.raises(ValueError, match="not a hybridcv records bundle"):
        read_bundle(path)
    path.write_bytes(b"not gzip")
    with pytest.raises(ValueError, match="not a readable gzip"):
        read_bundle(path)
    with pytest.raises(ValueError, match="named \\*.jsonl.gz"):
        write_bundle(tmp_path / "x.json", [rec])


def test_restore_then_resume_trains_nothing_already_in_the_bundle(study, tmp_path):
    assert main(["sweep", "collect", str(study), "--format", "records", "-o",
                 str(tmp_path / "all")]) == 0
    fresh = tmp_path / "fresh"
    assert main(["sweep", "restore", str(tmp_path / "all.jsonl.gz"), "-o", str(fresh)]) == 0
    assert sorted(p.name for p in (fresh / "runs").glob("*.json")) == sorted(
        p.name for p in (study / "runs").glob("*.json"))
    assert (fresh / "study.json").is_file()
    from hybridcv.sweep.results import study_status

    assert study_status(fresh).pending == study_status(study).pending == 0
    assert main(["sweep", "restore", str(tmp_path / "all.jsonl.gz"), "-o", str(fresh)]) == 0


PART = """name = "part"
[train]
epochs = 2
[[group]]
kind = "classical"
modes = [1]
layers = [1]
seeds = 3
"""


def test_restore_into_another_study_takes_only_its_runs(study, tmp_path, capsys):
    """``sweep restore --study``: a study sharing runs with the bundle's gets those runs (by run
    id) under its own manifest, and only the rest is left to train."""
    from hybridcv.sweep.executors import read_manifest
    from hybridcv.sweep.results import study_status
    from hybridcv.sweep.study_file import load_study

    assert main(["sweep", "collect", str(study), "--format", "records", "-o",
                 str(tmp_path / "all"), "-q"]) == 0
    (tmp_path / "part.toml").write_text(PART)
    part = load_study(tmp_path / "part.toml")
    out = tmp_path / "part"
    bundle = str(tmp_path / "all.jsonl.gz")
    capsys.readouterr()
    assert main(["sweep", "restore", bundle, "--study", str(tmp_path / "part.toml"),
                 "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == (
        f"2 records restored into {out} (0 were already there; 2 not of study 'part' left out)")
    shared = {r.run_id for r in part.runs()} & {r["run_id"] for r in load_records(study)}
    assert len(shared) == 2  # classical seeds 0 and 1; the hybrid and the lossy run are not part's
    assert {p.stem for p in (out / "runs").glob("*.json")} == shared
    assert read_manifest(out) == part.with_output(out)
    assert study_status(out).pending == 1  # seed 2, the one run the bundle does not hold
    # a folder of another study's definition is refused, naming it, and nothing is written
    before = sorted((study / "runs").iterdir())
    assert main(["sweep", "restore", bundle, "--study", str(tmp_path / "part.toml"),
                 "-o", str(study)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds a different definition of study 'v1-fixture'" in err
    assert sorted((study / "runs").iterdir()) == before
    assert read_manifest(study).name == "v1-fixture"
    # --force replaces the manifest and keeps the folder's records
    assert main(["sweep", "restore", bundle, "--study", str(tmp_path / "part.toml"),
                 "-o", str(study), "--force", "-q"]) == 0
    assert read_manifest(study) == part.with_output(study)
    assert sorted((study / "runs").iterdir()) == before
    assert main(["sweep", "restore", bundle, "--force", "-o", str(tmp_path / "x")]) == 2
    assert "--force needs --study" in capsys.readouterr().err


def test_collect_reads_a_bundle_and_status_names_it(study, tmp_path, monkeypatch, capsys):
    """``sweep collect BUNDLE`` writes the bundle's table (the folder's rows), not a traceback
    from reading the gzip as a study file; ``--format records`` and ``sweep status`` on a bundle
    are refused, naming it."""
    import pandas as pd

    monkeypatch.chdir(tmp_path)
    for fmt, out in (("records", "all"), ("csv", "folder")):
        assert main(["sweep", "collect", str(study), "--format", fmt, "-o", out, "-q"]) == 0
    assert main(["sweep", "collect", "all.jsonl.gz", "--format", "csv", "-o", "named",
                 "-q"]) == 0
    assert main(["sweep", "collect", "all.jsonl.gz", "--format", "csv", "-q"]) == 0  # ./all.csv
    folder = pd.read_csv(tmp_path / "folder.csv")
    assert len(folder) == 4
    for name in ("named.csv", "all.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(tmp_path / name), folder)
    capsys.readouterr()
    assert main(["sweep", "collect", "all.jsonl.gz", "--format", "records"]) == 2
    assert "'all.jsonl.gz' is a records bundle already" in capsys.readouterr().err
    assert main(["sweep", "status", "all.jsonl.gz"]) == 2
    assert "'all.jsonl.gz' is a records bundle (its runs" in capsys.readouterr().err
