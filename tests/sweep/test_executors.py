"""Executors on configs/smoke.toml: in-process (CLI subprocess), a real Dask LocalCluster with two
workers, a study killed with SIGKILL and resumed as two concurrent shards, failures and status.

Every subprocess and Dask worker shares one temporary HYBRIDCV_CACHE_DIR (a_max cache and JAX's
persistent compilation cache), so only the first run compiles.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import assert_golden
from fakes import fake_train_run
from hybridcv.cli.app import main
from hybridcv.records import RUNS_DIR, load_records, record_run_id
from hybridcv.sweep.executors import read_manifest, run_study, write_manifest
from hybridcv.sweep.results import collect_table, study_status
from hybridcv.sweep.study_file import load_study
from hybridcv.sweep.worker import default_compile_cache, error_path

SMOKE = load_study("smoke")
METRICS = ["max_val_acc", "final_val_acc", "final_train_acc"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    d = tmp_path_factory.mktemp("hybridcv-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("HYBRIDCV_CACHE_DIR", str(d))
    yield d
    mp.undo()


def cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hybridcv", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ), **kw)


def finish(proc: subprocess.Popen, timeout: float = 240) -> str:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err
    return err


def by_run(df: pd.DataFrame) -> pd.DataFrame:
    return df.set_index("run_id").sort_index()[METRICS]


def record_ids(d: Path) -> list[str]:
    return sorted(p.stem for p in (d / RUNS_DIR).glob("*.json") if not p.name.startswith("."))


@pytest.fixture(scope="module")
def reference(cache, tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    """An uninterrupted in-process run of the smoke study, through the CLI."""
    out = tmp_path_factory.mktemp("inprocess")
    err = finish(cli("sweep", "run", "smoke", "--output", str(out)))
    assert "6 runs trained, 0 already done, 0 tasks failed" in err
    return out, collect_table(out)


def test_inprocess_run_writes_store_and_table(reference):
    out, df = reference
    assert record_ids(out) == sorted(r.run_id for r in SMOKE.runs())
    assert read_manifest(out) == SMOKE.with_output(out)
    manifest = json.loads((out / "study.json").read_text())
    assert manifest["n_runs"] == 6 and len(manifest["tasks"]) == 3
    assert list(df["kind"]) == ["hybrid"] * 2 + ["classical"] * 4
    assert list(df["n_params"]) == [120, 120, 69, 69, 124, 124]
    assert list(df["cutoff"].astype(object).where(df["cutoff"].notna(), None)) == \
        [4, 4, None, None, None, None]
    assert (df["epochs"] == 3).all()
    for _, row in df.iterrows():  # acc is k/300 and the max covers the final epoch
        assert 0.0 <= row["final_val_acc"] <= row["max_val_acc"] <= 1.0
        assert abs(row["max_val_acc"] * 300 - round(row["max_val_acc"] * 300)) < 1e-3
    for rec_path in (out / RUNS_DIR).glob("*.json"):
        rec = json.loads(rec_path.read_text())
        assert record_run_id(rec) == rec_path.stem == rec["run_id"]
        assert rec["task_id"] in {t.task_id for t in SMOKE.tasks()}
        assert len(rec["metrics"]["val_acc"]) == 4  # untrained + 3 epochs
    # the same seeds give the same records as before the redesign (issue 12)
    assert_golden(load_records(out), expect=6)


def test_rerun_skips_finished_runs(reference, capsys):
    out, _ = reference
    before = {p.name: p.stat().st_mtime_ns for p in (out / RUNS_DIR).glob("*.json")}
    assert main(["sweep", "run", "smoke", "--output", str(out)]) == 0  # nothing to compile
    assert "0 runs trained, 6 already done" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in (out / RUNS_DIR).glob("*.json")} == before


def test_dask_local_cluster_matches_inprocess(reference, tmp_path, cache):
    pytest.importorskip("distributed")
    res = run_study(SMOKE, tmp_path, executor="dask", workers=2, progress=False,
                    compile_cache=default_compile_cache())
    assert res.ok and res.trained == 6 and res.tasks_run == 3
    assert record_ids(tmp_path) == record_ids(reference[0])
    a, b = by_run(reference[1]), by_run(collect_table(tmp_path))
    assert list(a.index) == list(b.index)
    np.testing.assert_allclose(b.to_numpy(), a.to_numpy(), rtol=0, atol=1e-6)
    assert not (tmp_path / "progress").exists() or not any((tmp_path / "progress").iterdir())


def test_sigkill_then_resume_as_two_shards(reference, tmp_path):
    out = tmp_path / "study"
    proc = cli("sweep", "run", "smoke", "--output", str(out), "--no-progress")
    deadline = time.monotonic() + 240
    # kill as soon as the first task (cheapest first: classical M1, 2 runs) is stored: mid-study,
    # and away from the instant of a record write, so resumed ensembles match the reference
    while not (out / RUNS_DIR).is_dir() or len(record_ids(out)) < 2:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    survivors = {p.name: p.read_bytes() for p in (out / RUNS_DIR).glob("*.json")}
    assert 0 < len(survivors) < 6, "the kill should land mid-study"
    # a half-written temporary file, as a kill during a write would leave, is ignored
    (out / RUNS_DIR / ".tmp-deadbeef.json").write_text('{"spec": ')

    shards = [cli("sweep", "run", "smoke", "--output", str(out), "--shard", f"{i}/2",
                  "--no-progress") for i in range(2)]
    for p in shards:  # two shards at once, as a job array would run them
        finish(p)
    ids = record_ids(out)
    assert ids == sorted(r.run_id for r in SMOKE.runs())  # every run exactly once
    for name, data in survivors.items():  # finished runs were not retrained
        assert (out / RUNS_DIR / name).read_bytes() == data
    a, b = by_run(reference[1]), by_run(collect_table(out))
    assert list(a.index) == list(b.index)
    np.testing.assert_allclose(b.to_numpy(), a.to_numpy(), rtol=0, atol=1e-6)
    st = study_status(out)
    assert (st.runs, st.done, st.pending, st.failed) == (6, 6, 0, 0)


def test_status_and_collect_cli(reference, capsys, tmp_path):
    out, df = reference
    assert main(["sweep", "status", str(out)]) == 0
    text = capsys.readouterr().out
    assert "study 'smoke'" in text and "6 runs, 6 done, 0 pending, 0 failed" in text
    assert "hybrid-M2-L1-c4" in text and "classical-M2-L1" in text
    assert main(["sweep", "status", str(out), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert [(s["size"], s["done"]) for s in st["sizes"]] == [
        ("hybrid-M2-L1-c4", 2), ("classical-M1-L1", 2), ("classical-M2-L1", 2)]
    pytest.importorskip("pyarrow")
    prefix = tmp_path / "table"
    assert main(["sweep", "collect", str(out), "--output", str(prefix)]) == 0
    pq = pd.read_parquet(f"{prefix}.parquet")
    csv = pd.read_csv(f"{prefix}.csv")
    assert list(pq["run_id"]) == list(df["run_id"]) == list(csv["run_id"])
    for col in ("kind", "modes", "layers", "cutoff", "n_params", "seed", "max_val_acc",
                "final_val_acc", "final_train_acc", "min_trace", "wall_time_s", "run_id"):
        assert col in pq.columns
    np.testing.assert_array_equal(pq["max_val_acc"], csv["max_val_acc"])


# ---- no training: failures, manifests, options -------------------------------------------------
def test_failed_task_is_reported_and_retried(tmp_path, monkeypatch, capsys):
    import hybridcv.train.driver as driver

    def boom(run, *a, **k):
        if run.kind == "hybrid":
            raise FloatingPointError("simulated divergence")
        return fake_train_run(run, *a, **k)

    monkeypatch.setattr(driver, "train_run", boom)
    res = run_study(SMOKE, tmp_path, progress=True)
    assert [t for t, _ in res.failed] == ["hybrid-M2-L1-c4-s0-1"]
    assert res.trained == 4
    err = capsys.readouterr().err
    assert "smoke" in err and "runs" in err  # the progress bar
    info = json.loads(error_path(tmp_path, "hybrid-M2-L1-c4-s0-1").read_text())
    assert info["error"] == "FloatingPointError: simulated divergence"
    assert "Traceback" in info["traceback"]
    st = study_status(tmp_path)
    assert (st.done, st.pending, st.failed) == (4, 0, 2)
    assert st.errors == {"hybrid-M2-L1-c4-s0-1": "FloatingPointError: simulated divergence"}
    assert main(["sweep", "status", str(tmp_path)]) == 0
    assert "failed tasks" in capsys.readouterr().out

    monkeypatch.setattr(driver, "train_run", fake_train_run)
    res = run_study(SMOKE, tmp_path, progress=False)
    assert res.ok and res.trained == 2 and res.already_done == 4
    assert not error_path(tmp_path, "hybrid-M2-L1-c4-s0-1").exists()
    assert study_status(tmp_path).done == 6


def test_cli_exit_code_1_on_failure(tmp_path, monkeypatch, capsys):
    import hybridcv.train.driver as driver

    def boom(*a, **k):
        raise RuntimeError("nope")

    monkeypatch.setattr(driver, "train_run", boom)
    assert main(["sweep", "run", "smoke", "--output", str(tmp_path), "--no-progress",
                 "--no-compile-cache"]) == 1
    err = capsys.readouterr().err
    assert "3 tasks failed" in err and "sweep status" in err


def test_manifest_guards_other_definitions(tmp_path):
    write_manifest(SMOKE, tmp_path)
    write_manifest(SMOKE.with_output("elsewhere"), tmp_path)  # same definition: fine
    other = load_study("paper")
    with pytest.raises(ValueError, match="holds a different definition of study 'smoke'"):
        write_manifest(other, tmp_path)
    write_manifest(other, tmp_path, force=True)
    assert read_manifest(tmp_path).name == "paper"


def test_status_of_a_non_study_folder(tmp_path, capsys):
    assert main(["sweep", "status", str(tmp_path)]) == 2
    assert "has no study.json" in capsys.readouterr().err
    assert main(["sweep", "collect", str(tmp_path)]) == 2
    assert "holds no run records" in capsys.readouterr().err


def test_dry_run_and_bad_options(tmp_path, capsys):
    assert main(["sweep", "run", "paper", "--dry-run", "--shard", "1/4",
                 "--output", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "890 runs in 64 tasks" in out and "tasks of shard 1/4" in out
    assert not (tmp_path / "p").exists()
    assert main(["sweep", "run", "smoke", "--workers", "0"]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err
    assert main(["sweep", "run", "smoke", "--print-job-script"]) == 2
    assert "needs --slurm" in capsys.readouterr().err


def test_missing_dask_gives_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["sweep", "run", "smoke", "--workers", "2", "--output", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "install hybridcv[dask]" in err
    monkeypatch.setitem(sys.modules, "dask_jobqueue", None)
    monkeypatch.delitem(sys.modules, "distributed")
    assert main(["sweep", "run", "smoke", "--slurm", "--print-job-script"]) == 2
    assert "install hybridcv[slurm]" in capsys.readouterr().err


def test_print_slurm_job_script(tmp_path, capsys):
    pytest.importorskip("dask_jobqueue")
    assert main(["sweep", "run", "smoke", "--output", str(tmp_path), "--slurm", "--queue", "gpu",
                 "--gpus", "1", "--cores", "4", "--memory", "16GB", "--walltime", "01:30:00",
                 "--job-prologue", "module load cuda", "--print-job-script"]) == 0
    script = capsys.readouterr().out
    for line in ("#SBATCH -J hybridcv", "#SBATCH -p gpu", "#SBATCH --cpus-per-task=4",
                 "#SBATCH -t 01:30:00", "#SBATCH --gres=gpu:1", "module load cuda",
                 "--nthreads 1"):
        assert line in script
    assert not (tmp_path / RUNS_DIR).exists()  # nothing submitted, nothing trained
