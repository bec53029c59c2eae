"""Issue 13, "Nothing silently wrong": one test (or a few) per case of the issue, each checking
the behaviour that was wrong before -- a diverged run saved as a result, no size guard, damaged
records that block a study, NaN from ``simulate``, unchecked record versions, folders created
before validation, two writers training everything twice, a dry run that skips checks, and the
small misleading messages of case 9.

Training is real only where divergence itself is the subject (tiny networks, a few epochs);
the study tests swap in a fake trainer, as tests/sweep/test_executors.py does.
"""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pytest

from hybridcv.cli.app import main
from hybridcv.records import (
    READABLE_VERSIONS,
    RUNS_DIR,
    RecordError,
    load_records,
    read_record,
    record_run_id,
)
from hybridcv.sweep import claims
from hybridcv.sweep.executors import run_study
from hybridcv.sweep.results import study_status
from hybridcv.sweep.study_file import load_study

REPO = Path(__file__).resolve().parents[1]
V1 = Path(__file__).resolve().parent / "data" / "records_v1"
SMOKE = load_study("smoke")


def one_line_error(capsys) -> str:
    """The command's stderr: exactly one ``hybridcv: error:`` line and no traceback."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    errors = [ln for ln in lines if ln.startswith("hybridcv: error:")]
    assert len(errors) == 1, err
    return errors[0]


# ---- 1. divergence is a first-class outcome ----------------------------------------------------
@pytest.fixture(scope="module")
def diverged_folder(tmp_path_factory) -> Path:
    """`hybridcv train` of a tiny hybrid at a learning rate that diverges in epoch 1."""
    out = tmp_path_factory.mktemp("diverged") / "run"
    code = main(["train", "--modes", "1", "--cutoff", "3", "--a-max", "0.3", "--lr", "100",
                 "--seeds", "2", "--epochs", "2", "--out", str(out), "--quiet", "--no-figures"])
    assert code == 3  # EXIT_DIVERGED: every run diverged
    return out


def test_diverged_runs_are_recorded_as_such_in_strict_json(diverged_folder):
    files = sorted((diverged_folder / RUNS_DIR).glob("*.json"))
    assert len(files) == 2
    for f in files:
        text = f.read_text()
        assert "NaN" not in text and "Infinity" not in text
        rec = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c}"))
        assert rec["status"] == "diverged" and rec["diverged_epoch"] == 1
        assert rec["max_val_acc"] is None and rec["min_trace"] is None
        assert rec["metrics"]["val_acc"][0] is not None  # the untrained network was finite
        assert all(v is None for v in rec["metrics"]["val_acc"][1:])
        leaves = jax.tree_util.tree_leaves(rec["params"])
        assert len(leaves) == rec["n_params"]
        assert all(isinstance(v, float) and np.isfinite(v) for v in leaves)  # frozen, finite


def test_report_counts_diverged_apart_from_failed(diverged_folder, tmp_path, capsys):
    assert main(["report", str(diverged_folder), "--output", str(tmp_path / "rep")]) == 0
    stats = (tmp_path / "rep" / "stats.md").read_text()
    assert "| diverged |" in stats.splitlines()[0]
    row = stats.splitlines()[2].split("|")
    assert row[7].strip() == "0.0 %" and row[8].strip() == "100.0 %"  # failed 0, diverged 100
    assert main(["sweep", "status", str(diverged_folder)]) == 0
    assert "2 done, 0 pending, 0 failed, 2 diverged" in capsys.readouterr().out


def test_export_and_noise_refuse_a_diverged_run(diverged_folder, tmp_path, capsys):
    assert main(["export", str(diverged_folder), "--seed", "0", "--format", "blackbird",
                 "--out", str(tmp_path / "exp")]) == 2
    assert "diverged at epoch 1" in one_line_error(capsys)
    assert not (tmp_path / "exp").exists()
    assert main(["noise", str(diverged_folder), "--out", str(tmp_path / "noise"), "-q"]) == 2
    assert "diverged" in one_line_error(capsys)
    assert not (tmp_path / "noise").exists()


def test_the_cli_says_every_run_diverged(capsys, tmp_path):
    out = tmp_path / "again"
    code = main(["train", "--modes", "1", "--cutoff", "3", "--a-max", "0.3", "--lr", "100",
                 "--seeds", "2", "--epochs", "2", "--out", str(out), "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert code == 3
    assert "every one of the 2 runs diverged" in err and "seed 0 (epoch 1)" in err
    assert "max validation accuracy" not in err


def test_one_diverging_seed_leaves_the_others_untouched(monkeypatch):
    """Under vmap each seed has its own status; a finite seed trains bit for bit as alone."""
    import jax.numpy as jnp

    from hybridcv.models.spec import HybridSpec
    from hybridcv.train import TrainConfig, Trainer, paper_data, train_ensemble

    spec, config, data = HybridSpec(1, 1, cutoff=3, a_max=0.3), TrainConfig(epochs=2), paper_data()
    _, clean, m_clean, _ = train_ensemble(spec, config, data, [0, 1], 0.3)
    init = Trainer.init

    def poisoned(self, seeds):  # seed 1 starts with a NaN parameter
        state = init(self, seeds)
        params = jax.tree_util.tree_map(lambda x: x.at[1].set(jnp.nan), state.params)
        return state._replace(params=params)

    monkeypatch.setattr(Trainer, "init", poisoned)
    _, both, m_both, _ = train_ensemble(spec, config, data, [0, 1], 0.3)
    assert list(m_both["diverged_epoch"]) == [-1, 0] and list(m_clean["diverged_epoch"]) == [-1, -1]
    for key in ("val_acc", "train_loss", "min_trace"):
        np.testing.assert_array_equal(m_both[key][0], m_clean[key][0])
    for a, b in zip(jax.tree_util.tree_leaves(both.params), jax.tree_util.tree_leaves(clean.params),
                    strict=True):
        np.testing.assert_array_equal(np.asarray(a)[0], np.asarray(b)[0])
    assert not np.asarray(both.ok)[1] and np.asarray(both.ok)[0]


@pytest.mark.parametrize("flag, value, message", [
    ("--lr", "1e6", "learning_rate 1e+06 cannot be meant"),
    ("--a-max", "1e6", "a_max 1e+06 is too large for cutoff 4"),
])
def test_values_that_cannot_be_meant_are_refused(flag, value, message, tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["train", "--cutoff", "4", flag, value, "--seeds", "2", "--epochs", "3",
                 "--out", str(out), "--quiet", "--no-figures"]) == 2
    assert message in one_line_error(capsys)
    assert not out.exists()


def test_bounds_apply_to_new_work_not_to_stored_records(tmp_path):
    """A record or manifest written before the bounds (a_max 1e6, lr 1e6) keeps reading."""
    from hybridcv.models.spec import HybridSpec, check_sane
    from hybridcv.train import TrainConfig

    spec, config = HybridSpec(2, 1, cutoff=4, a_max=1e6), TrainConfig(learning_rate=1e6)
    with pytest.raises(ValueError, match="too large for cutoff 4"):
        check_sane(spec)
    with pytest.raises(ValueError, match="cannot be meant"):
        config.check_sane()
    rec = read_record(sorted((V1 / RUNS_DIR).glob("*.json"))[0])
    rec = {**rec, "spec": spec.to_dict(), "train_config": config.to_dict()}
    rec["run_id"] = record_run_id(rec)
    (tmp_path / "old.json").write_text(json.dumps(rec))
    assert read_record(tmp_path / "old.json")["spec"]["a_max"] == 1e6


# ---- 2. size and memory guard ------------------------------------------------------------------
@pytest.mark.parametrize("argv, message", [
    (["simulate", "example", "--modes", "30", "--cutoff", "11"], "11^30 = 1.74e+31 amplitudes"),
    (["simulate", "example", "--modes", "9", "--cutoff", "11"], "9 modes at cutoff 11"),
    (["simulate", "example", "--modes", "2", "--cutoff", "100000"], "cutoff 100000"),
    (["train", "--modes", "30", "--out", "{tmp}/t"], "30 modes at cutoff 11"),
    (["train", "--modes", "9", "--out", "{tmp}/t"], "needs about"),
])
def test_sizes_that_cannot_fit_exit_2_with_the_estimate(argv, message, tmp_path, capsys,
                                                        monkeypatch):
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "24G")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    line = one_line_error(capsys)
    assert message in line
    assert not (tmp_path / "t").exists()


def test_memory_limit_is_named_and_can_be_lifted(capsys, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "1M")
    assert main(["simulate", "example", "--modes", "2", "--cutoff", "200"]) == 2
    line = one_line_error(capsys)
    assert "1.0 MiB is available ($HYBRIDCV_MEMORY_LIMIT)" in line and "needs about" in line
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "off")
    assert main(["simulate", "example", "--modes", "2", "--cutoff", "12"]) == 0


def test_the_paper_largest_configs_fit_24_gib():
    from dataclasses import replace

    from hybridcv.fock.memory import SizeError
    from hybridcv.models.spec import HybridSpec
    from hybridcv.sweep.study_file import load_study
    from hybridcv.train.guard import check_training, training_estimate

    paper = load_study("paper")
    worst = 0
    for entry in paper.entries:
        worst = max(worst, training_estimate(entry.run, paper.chunk_size))
    assert 1 * 2**30 < worst < 24 * 2**30 / 2  # margin: half of a 24 GiB machine
    os.environ["HYBRIDCV_MEMORY_LIMIT"] = "24G"
    try:
        for entry in paper.entries:
            check_training(entry.run, paper.chunk_size)
        big = replace(paper.entries[0].run, spec=HybridSpec(9, 1, 11))
        with pytest.raises(SizeError, match="needs about"):
            check_training(big, 10)
    finally:
        del os.environ["HYBRIDCV_MEMORY_LIMIT"]


# ---- 3. damaged records are found, named and healed ------------------------------------------
def _truncate(path: Path) -> None:
    text = path.read_text()
    path.write_text(text[: len(text) // 2])


def test_damaged_record_is_named_by_every_reader(fake_training, tmp_path, capsys):
    run_study(SMOKE, tmp_path, progress=False)
    bad = sorted((tmp_path / RUNS_DIR).glob("*.json"))[0]
    _truncate(bad)
    for argv in (["report", str(tmp_path), "-o", str(tmp_path / "rep")],
                 ["sweep", "collect", str(tmp_path), "-o", str(tmp_path / "tab")],
                 ["export", str(tmp_path), "--seed", "0", "--format", "blackbird", "--out",
                  str(tmp_path / "exp")],
                 ["noise", str(tmp_path), "-q"]):
        assert main(argv) == 2, argv
        line = one_line_error(capsys)
        assert bad.name in line and "damaged record: not valid JSON" in line, argv
        assert "sweep run" in line  # says how to heal it


def test_status_counts_damaged_and_run_moves_it_aside_and_retrains(fake_training, tmp_path,
                                                                    capsys):
    run_study(SMOKE, tmp_path, progress=False)
    clean = {p.name: json.loads(p.read_text()) for p in (tmp_path / RUNS_DIR).glob("*.json")}
    bad = sorted((tmp_path / RUNS_DIR).glob("*.json"))[1]
    _truncate(bad)
    st = study_status(tmp_path)
    assert (st.done, st.damaged, st.pending) == (5, 1, 0)
    assert main(["sweep", "status", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "5 done, 0 pending, 0 failed, 1 damaged" in out and bad.name in out
    fake_training.clear()
    assert main(["sweep", "run", str(tmp_path), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "1 damaged record(s)" in err and "1 runs trained" in err
    assert len(fake_training) == 1 and len(fake_training[0][1]) == 1  # only that run
    kept = list((tmp_path / "damaged").glob(f"{bad.stem}.*.json"))
    assert len(kept) == 1
    healed = {p.name: json.loads(p.read_text()) for p in (tmp_path / RUNS_DIR).glob("*.json")}
    assert healed[bad.name]["ensemble_size"] == 1  # the run trained alone this time
    for rec in (healed[bad.name], clean[bad.name]):
        rec.pop("ensemble_size")
    assert healed == clean  # the same records as a clean run
    assert study_status(tmp_path).damaged == 0


def test_a_record_of_another_run_under_a_name_is_damaged(fake_training, tmp_path):
    run_study(SMOKE, tmp_path, progress=False)
    a, b = sorted((tmp_path / RUNS_DIR).glob("*.json"))[:2]
    a.write_text(b.read_text())
    with pytest.raises(RecordError, match=f"{a.name}: damaged record: it says run {b.stem}"):
        load_records(tmp_path)
    rec = json.loads(b.read_text())
    a.write_text(json.dumps({**rec, "run_id": a.stem}))  # renamed inside too: the hash tells
    with pytest.raises(RecordError, match=f"{a.name}: damaged record: its contents are run"):
        load_records(tmp_path)


def test_a_damaged_record_is_not_done_and_the_next_run_retrains_it(fake_training, tmp_path,
                                                                   capsys):
    """Case 3 without the new wording or fields: a truncated record is not a finished run for
    ``sweep status``, and the next ``sweep run`` of the study trains that run (and only it) again,
    giving the record a clean run gives."""
    run_study(SMOKE, tmp_path, progress=False)
    bad = sorted((tmp_path / RUNS_DIR).glob("*.json"))[1]
    clean = json.loads(bad.read_text())
    _truncate(bad)
    assert (study_status(tmp_path).done, study_status(tmp_path).pending) == (5, 0)
    assert main(["sweep", "status", str(tmp_path)]) == 0
    assert "5 done" in capsys.readouterr().out
    fake_training.clear()
    assert main(["sweep", "run", "smoke", "--output", str(tmp_path), "--no-progress"]) == 0
    assert fake_training == [(clean["spec"]["kind"], [clean["seed"]])]  # that run alone
    healed = json.loads(bad.read_text())
    healed.pop("ensemble_size"), clean.pop("ensemble_size")
    assert healed == clean
    assert study_status(tmp_path).done == 6


# ---- 4. simulate: no NaN, no numpy warnings ----------------------------------------------------
@pytest.mark.parametrize("amplitude, message", [
    (1e30, "overflowed (NaN or inf) at op 0 (Dgate [1e+30, 0.0] on modes [0])"),
    (1e308, "op 0 (Dgate): value 1e+308 overflows float32"),
])
def test_simulate_overflow_exits_2_naming_the_op(amplitude, message, tmp_path, capsys):
    circuit = tmp_path / "c.json"
    circuit.write_text(json.dumps([{"gate": "Dgate", "params": [amplitude, 0.0], "modes": [0]}]))
    out = tmp_path / "out.json"
    code = subprocess.run([sys.executable, "-m", "hybridcv", "simulate", str(circuit), "--modes",
                           "1", "--cutoff", "5", "-o", str(out)], capture_output=True, text=True,
                          timeout=120)
    assert code.returncode == 2
    assert message in code.stderr and "Warning" not in code.stderr
    assert len(code.stderr.strip().splitlines()) == 1
    assert not out.exists()


# ---- 5. record versions ----------------------------------------------------------------------
def test_unknown_record_version_is_refused_with_the_readable_ones(tmp_path, capsys):
    runs = tmp_path / RUNS_DIR
    runs.mkdir()
    src = sorted((V1 / RUNS_DIR).glob("*.json"))[0]
    rec = json.loads(src.read_text())
    rec["record_version"] = 99
    (runs / src.name).write_text(json.dumps(rec))
    assert main(["report", str(tmp_path)]) == 2
    line = one_line_error(capsys)
    assert "record_version 99 is not readable" in line and "it reads 1, 2, 3" in line
    assert READABLE_VERSIONS == (1, 2, 3, 4)


def test_a_newer_record_is_not_counted_done_nor_trained_over(fake_training, tmp_path, capsys):
    run_study(SMOKE, tmp_path, progress=False)
    path = sorted((tmp_path / RUNS_DIR).glob("*.json"))[0]
    rec = json.loads(path.read_text())
    rec["record_version"] = 99
    path.write_text(json.dumps(rec))
    st = study_status(tmp_path)
    assert (st.done, st.unreadable) == (5, 1)
    assert main(["sweep", "status", str(tmp_path)]) == 0
    assert "1 unreadable" in capsys.readouterr().out
    fake_training.clear()
    assert main(["sweep", "run", str(tmp_path), "--no-progress"]) == 0
    assert "cannot read (a newer record_version?) are left alone" in capsys.readouterr().err
    assert fake_training == [] and json.loads(path.read_text())["record_version"] == 99


def test_a_record_of_an_unknown_version_is_not_counted_done(fake_training, tmp_path, capsys):
    """Case 5 without the new fields: a record_version-99 file is not a finished run for
    ``sweep status``, and every reader refuses it, naming the file and the versions it reads."""
    run_study(SMOKE, tmp_path, progress=False)
    path = sorted((tmp_path / RUNS_DIR).glob("*.json"))[0]
    rec = json.loads(path.read_text())
    rec["record_version"] = 99
    path.write_text(json.dumps(rec))
    assert study_status(tmp_path).done == 5
    assert main(["sweep", "status", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "5 done" in out and "6 done" not in out
    readable = ", ".join(map(str, READABLE_VERSIONS))
    for argv in (["report", str(tmp_path), "-o", str(tmp_path / "rep")],
                 ["sweep", "collect", str(tmp_path), "-o", str(tmp_path / "tab")],
                 ["noise", str(tmp_path), "-q"]):
        assert main(argv) == 2, argv
        line = one_line_error(capsys)
        assert path.name in line and "record_version 99 is not readable" in line, argv
        assert f"(it reads {readable})" in line, argv
    fake_training.clear()
    assert main(["sweep", "run", "smoke", "--output", str(tmp_path), "--no-progress"]) == 0
    assert "0 runs trained, 5 already done, 1 unreadable (left alone)" in capsys.readouterr().err
    assert fake_training == [] and json.loads(path.read_text())["record_version"] == 99


def test_older_records_read_as_ok(tmp_path):
    assert {r["status"] for r in load_records(V1)} == {"ok"}
    v2 = dict(read_record(sorted((V1 / RUNS_DIR).glob("*.json"))[0]))
    v2.pop("status"), v2.pop("diverged_epoch")
    v2["record_version"] = 2
    (tmp_path / "v2.json").write_text(json.dumps(v2))
    assert read_record(tmp_path / "v2.json")["status"] == "ok"
    bundle = REPO / "data" / "studies" / "paper.jsonl.gz"
    if bundle.is_file():
        with gzip.open(bundle, "rt") as f:
            head, first = json.loads(f.readline()), json.loads(f.readline())
        # the shipped file, whichever version wrote it (v2 lines lack a status: read as ok)
        assert head["format"] == "hybridcv-records" and first.get("status", "ok") == "ok"
        records = load_records(bundle)
        assert len(records) == head["n_records"] and {r["status"] for r in records} == {"ok"}


# ---- 6. output folders only after validation ---------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["train", "--loss", "2"], ["train", "--shots", "0"], ["train", "--train-noise-bits", "0"],
    ["train", "--lr", "-1"], ["compare", "--lr", "-1"], ["compare", "--shots", "0"],
    ["cutoff-study", "--cutoffs", "3", "--lr", "-1"], ["train", "--a-max", "9"],
])
def test_no_output_folder_is_created_for_bad_input(argv, tmp_path, capsys):
    out = tmp_path / "made" / "here"
    assert main([*argv, "--out", str(out), "--quiet"]) == 2
    one_line_error(capsys)
    assert not (tmp_path / "made").exists()


# ---- 7. one writer per task: concurrent writers share the study --------------------------------
WRITER = """
import json, sys, time
sys.path.insert(0, {tests!r})
import hybridcv.train.driver as driver
from fakes import fake_train_run
from test_nothing_silently_wrong import SMOKE
from hybridcv.sweep.executors import run_study

trained = []

def fake(run, seeds, *a, **k):
    trained.append(len(seeds))
    return fake_train_run(run, seeds, *a, delay=0.6, **k)

driver.train_run = fake
res = run_study(SMOKE, sys.argv[1], progress=False)
print(json.dumps([sum(trained), res.trained, res.already_done,
                  len(getattr(res, "left", []))]))
"""


def test_two_writers_on_one_folder_train_every_run_once(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER.format(tests=str(Path(__file__).parent)))
    folder = tmp_path / "study"
    procs = [subprocess.Popen([sys.executable, str(script), str(folder)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    assert sum(r[0] for r in results) == 6  # 6 runs, each trained once
    assert all(r[0] == r[1] for r in results)
    assert study_status(folder).done == 6
    assert not (folder / claims.CLAIMS_DIR).exists()


def test_a_live_claim_is_left_and_a_stale_one_taken(fake_training, tmp_path, capsys):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        task = SMOKE.tasks()[0].task_id
        path = claims.claim_path(tmp_path, task)
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({"pid": sleeper.pid, "host": os.uname().nodename}))
        res = run_study(SMOKE, tmp_path, progress=False)
        assert res.trained == 4 and [t for t, *_ in res.left] == [task]
        assert f"pid {sleeper.pid}" in res.left[0][1]
    finally:
        sleeper.kill()
        sleeper.wait()
    res = run_study(SMOKE, tmp_path, progress=False)  # the holder is gone: its claim is stale
    assert res.trained == 2 and not res.left and study_status(tmp_path).done == 6


def test_a_paused_writer_keeps_its_claim_a_reused_pid_does_not(fake_training, tmp_path):
    """A holder stopped (SIGSTOP) past the stale age still exists: its task is left to it. A
    claim whose PID now names another process (another start time) is stale at once."""
    import signal
    import time

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        start = claims.start_time(sleeper.pid)
        assert start is not None and start != claims.start_time(os.getpid())
        os.kill(sleeper.pid, signal.SIGSTOP)
        task = SMOKE.tasks()[0].task_id
        path = claims.claim_path(tmp_path, task)
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({"pid": sleeper.pid, "host": os.uname().nodename,
                                    "start": start}))
        past = time.time() - 2 * claims.STALE_AFTER_S
        os.utime(path, (past, past))  # not refreshed for twice the stale age: it is paused
        res = run_study(SMOKE, tmp_path, progress=False)
        assert res.trained == 4 and [t for t, *_ in res.left] == [task]
        path.write_text(json.dumps({"pid": sleeper.pid, "host": os.uname().nodename,
                                    "start": "another-boot:1"}))  # the PID, reused
        res = run_study(SMOKE, tmp_path, progress=False)
        assert res.trained == 2 and not res.left and study_status(tmp_path).done == 6
    finally:
        sleeper.kill()
        sleeper.wait()


def test_claims_record_the_holder_s_start_time(tmp_path):
    with claims.held(tmp_path, "t") as (mine, _):
        info = json.loads(claims.claim_path(tmp_path, "t").read_text())
    assert mine and info["pid"] == os.getpid()
    assert info["start"] == claims.start_time(os.getpid())


# ---- 8. --dry-run applies every check of the real run ------------------------------------------
def test_dry_run_refuses_what_the_run_refuses(fake_training, tmp_path, capsys):
    run_study(SMOKE, tmp_path, progress=False)
    argv = ["sweep", "run", "smoke", "--output", str(tmp_path)]
    other = ["--loss", "0.5"]  # another definition of the study: a manifest mismatch
    assert main([*argv, *other]) == 2
    real = one_line_error(capsys)
    assert main([*argv, *other, "--dry-run"]) == 2
    assert one_line_error(capsys) == real and "different definition" in real
    assert main([*argv, "--dry-run"]) == 0
    assert "0 runs to train" in capsys.readouterr().out


def test_dry_run_applies_the_memory_guard(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "1K")
    assert main(["sweep", "run", "smoke", "--output", str(tmp_path / "s"), "--dry-run"]) == 2
    assert "needs about" in one_line_error(capsys)
    assert not (tmp_path / "s").exists()


# ---- 9. small misleading messages --------------------------------------------------------------
def test_export_lists_the_records_that_match(fake_training, tmp_path, capsys):
    study = load_study("smoke")
    run_study(study, tmp_path, progress=False)
    code = main(["export", str(tmp_path), "--seed", "5", "--format", "blackbird", "--out",
                 str(tmp_path / "e")])
    assert code == 2
    line = one_line_error(capsys)
    assert "no hybrid run in" in line and "matches the selection" in line
    assert line.count("seed") == 2  # lists the 2 hybrid runs, not all 6 records
    from hybridcv.export.bundle import select_record

    # seed 0 matches one hybrid and two classical runs: the hybrid is the one to export
    assert select_record(tmp_path, seed=0)["spec"]["kind"] == "hybrid"


def test_collect_into_a_path_under_a_file_is_one_clear_line(fake_training, tmp_path, capsys):
    run_study(SMOKE, tmp_path, progress=False)
    (tmp_path / "regfile").write_text("x")
    assert main(["sweep", "collect", str(tmp_path), "-o", str(tmp_path / "regfile" / "x")]) == 2
    line = one_line_error(capsys)
    assert "Errno" not in line and "regfile' is a file, not a folder" in line


def test_absurd_layer_counts_are_refused_at_once(tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["train", "--kind", "classical", "--layers", "100000", "--out",
                 str(tmp_path / "x")]) == 2
    assert "layers must be in 1..100, got 100000" in one_line_error(capsys)
    assert time.perf_counter() - t0 < 5 and not (tmp_path / "x").exists()
