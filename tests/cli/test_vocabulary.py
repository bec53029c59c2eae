"""One CLI vocabulary (issue 14, "Why" 5-8): ``--output/-o`` everywhere with ``--out`` as a
hidden alias and no command requiring it, ``--json`` and ``--quiet/-q`` on every command, help
text for every flag, a packaged study name over a same-named local folder, progress that fits
where stderr goes, Parquet by default and a readable device name.

Training here is the stand-in of tests/sweep/test_executors.py (records with the right ids, no
JAX), except for the two tiny classical ensembles that check the real training path.
"""

from __future__ import annotations

import argparse
import json
import re
import tomllib
from pathlib import Path

import pytest

from hybridcv.cli.app import build_parser, main
from hybridcv.records import record_run_id

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _isolated(isolated_cache):
    """Every test here has its own cache directory."""


@pytest.fixture
def fake_training(monkeypatch):
    """The training driver replaced by records with the right ids (accuracy 0.5 + seed / 100),
    reporting every epoch to the progress callback with numpy metrics."""
    from fakes import patch_training

    return patch_training(monkeypatch, metrics=True, device="cpu")


# ---- the parser --------------------------------------------------------------------------------
def _commands(parser: argparse.ArgumentParser, prefix: str = "hybridcv"
              ) -> list[tuple[str, argparse.ArgumentParser]]:
    """``(command line, parser)`` of every parser below the top (every subcommand, nested)."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.append((f"{prefix} {name}", sub))
                out += _commands(sub, f"{prefix} {name}")
    return out


def _leaves() -> list[tuple[str, argparse.ArgumentParser]]:
    return [(name, p) for name, p in _commands(build_parser())
            if not any(isinstance(a, argparse._SubParsersAction) for a in p._actions)]


def _visible(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if a.help is not argparse.SUPPRESS]


def test_every_flag_of_every_command_has_help():
    missing = []
    parser = build_parser()
    for name, p in [("hybridcv", parser), *_commands(parser)]:
        for a in _visible(p):
            if isinstance(a, argparse._SubParsersAction):
                missing += [f"{name} {c.dest}" for c in a._choices_actions
                            if not (c.help or "").strip()]
            elif not (a.help or "").strip():
                missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert not missing, f"flags without help text: {missing}"


def test_compare_help_names_every_training_flag(capsys):
    assert main(["compare", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for flag, words in (("--seeds", "number of seeds"), ("--epochs", "epochs (default"),
                        ("--lr", "learning rate"), ("--batch-size", "minibatch size"),
                        ("--l1", "L1 weight"), ("--output", "default ./hybridcv-compare"),
                        ("--quiet", "nothing but warnings and errors")):
        assert flag in text and words in text, flag
    assert "--out " not in text  # the old spelling works but is not advertised


def test_output_json_and_quiet_on_every_command():
    for name, p in _leaves():
        strings = {s for a in p._actions for s in a.option_strings}
        assert {"--json", "--quiet", "-q"} <= strings, name
        outputs = [a for a in p._actions if a.dest == "output"]
        if not outputs:
            continue
        visible = [a for a in outputs if a.help is not argparse.SUPPRESS]
        assert len(visible) == 1 and {"--output", "-o"} <= set(visible[0].option_strings), name
        assert not any(a.required for a in outputs), f"{name} requires its output"
        for a in outputs:
            assert "--out" not in a.option_strings or a.help is argparse.SUPPRESS, name


@pytest.mark.parametrize("command", ["compare", "train", "noise", "export", "cutoff-study"])
def test_the_commands_that_had_out_take_output_and_o(command):
    p = dict(_leaves())[f"hybridcv {command}"]
    base = {"noise": ["DIR"], "export": ["SRC", "--format", "blackbird"]}.get(command, [])
    for flag in ("--output", "-o", "--out"):
        assert p.parse_args([*base, flag, "somewhere"]).output == "somewhere", flag


# ---- --json and -q -----------------------------------------------------------------------------
def test_train_json_quiet_and_default_output(tmp_path, monkeypatch, capsys):
    """A real (tiny) classical ensemble: --json is the whole of stdout and names a readable
    device; -q prints nothing at all; without -o the runs go to ./hybridcv-train-SIZE."""
    monkeypatch.chdir(tmp_path)
    argv = ["train", "--kind", "classical", "--modes", "1", "--seeds", "2", "--epochs", "2",
            "--no-figures"]
    assert main([*argv, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["n_params"] == 69 and got["seeds"] == [0, 1] and got["epochs"] == 2
    assert got["device"] == "cpu"  # not "cpu:cpu"
    assert got["output"] == "hybridcv-train-classical-M1-L1"
    assert len(list((tmp_path / got["output"] / "runs").glob("*.json"))) == 2
    assert main([*argv, "-q"]) == 0  # both runs are there: nothing trains, nothing is said
    assert capsys.readouterr() == ("", "")


def test_sweep_run_status_collect_json_and_quiet(fake_training, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["sweep", "run", "smoke", "-o", str(out), "--json", "--no-compile-cache"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert (res["study"], res["trained"], res["already_done"], res["failed"]) == (
        "smoke", 6, 0, [])
    assert main(["sweep", "run", "smoke", "-o", str(out), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["sweep", "status", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["done"] == 6
    assert main(["sweep", "collect", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["runs"] == 6
    assert got["files"] == [str(out / "results.parquet"), str(out / "results.csv")]
    assert main(["sweep", "collect", str(out), "-q", "--format", "records"]) == 0
    assert capsys.readouterr() == ("", "")


def test_restore_defaults_to_where_sweep_run_resumes(fake_training, tmp_path, monkeypatch,
                                                     capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "run", "smoke", "-o", str(tmp_path / "s"), "-q"]) == 0
    assert main(["sweep", "collect", str(tmp_path / "s"), "--format", "records", "-q"]) == 0
    assert main(["sweep", "restore", str(tmp_path / "s" / "results.jsonl.gz"), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert (got["output"], got["written"], got["present"]) == ("studies/smoke", 6, 0)
    assert main(["sweep", "run", "smoke", "--no-progress"]) == 0  # resumes it: nothing to train
    assert "0 runs trained, 6 already done" in capsys.readouterr().err


def test_json_and_quiet_exclude_each_other(capsys):
    assert main(["sweep", "status", "x", "--json", "-q"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err


# ---- a packaged study name over a same-named local folder --------------------------------------
def test_packaged_study_wins_over_a_same_named_folder(fake_training, tmp_path, monkeypatch,
                                                      capsys):
    """Issue 14, Why 5: from a directory that holds smoke/, 'sweep run smoke --output .../smoke'
    runs the packaged study and says so; ./smoke is the folder."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "smoke").mkdir()
    code = main(["sweep", "run", "smoke", "--output", str(tmp_path / "smoke"), "--no-progress",
                 "--no-compile-cache"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert ("study 'smoke': the packaged study (a local folder 'smoke/' exists; pass ./smoke "
            "to use it)") in err
    assert "6 runs trained" in err
    # resumed from the parent, by name (the packaged study) and by path (its study.json)
    assert main(["sweep", "run", "smoke", "-o", "smoke", "--no-progress"]) == 0
    assert "6 already done" in capsys.readouterr().err
    assert main(["sweep", "run", "./smoke", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "6 already done" in err and "packaged study" not in err


def test_a_path_argument_takes_the_local_file_or_folder(tmp_path, monkeypatch):
    from hybridcv.sweep.study_file import load_study, locate_study

    monkeypatch.chdir(tmp_path)
    (tmp_path / "smoke").mkdir()
    assert locate_study("smoke").kind == "packaged" and locate_study("smoke").note
    assert locate_study("./smoke").kind == "folder"
    assert locate_study("paper").note is None  # no local 'paper': nothing to say
    assert locate_study("paper.toml").kind == "packaged"  # no such file: the packaged one
    (tmp_path / "paper.toml").write_text('name = "mine"\n[[group]]\nkind = "classical"\n'
                                         'modes = 1\nlayers = 1\nseeds = 1\n')
    assert locate_study("paper.toml").kind == "file"  # ends in .toml: a path, and it exists
    assert load_study("paper.toml").name == "mine"
    assert load_study("paper").name == "paper"
    with pytest.raises(FileNotFoundError, match=r"study file 'nope' not found \(packaged"):
        locate_study("nope")


# ---- progress that fits where it goes ------------------------------------------------------------
_LINE = re.compile(r"^smoke: .*\d+/6 runs .*elapsed \d+:\d\d:\d\d  eta (\d+:\d\d:\d\d|\?)$")


def test_redirected_sweep_run_logs_plain_lines(fake_training, tmp_path, capsys):
    """Issue 14, Why 7: stderr not a terminal (captured): no carriage returns, one plain line
    per finished task with elapsed and ETA, and epoch lines with loss and accuracy."""
    assert main(["sweep", "run", "smoke", "-o", str(tmp_path / "s"), "--no-compile-cache"]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("smoke: ")]
    assert len([ln for ln in lines if " runs done (" in ln]) == 3  # three tasks
    assert all(_LINE.match(ln) for ln in lines), lines
    assert "6/6 runs done" in lines[-1]
    assert any(re.search(r"epoch \d+/\d+  loss [\d.]+  acc [\d.]+", ln) for ln in lines)


def test_redirected_train_logs_lines_and_quiet_logs_nothing(tmp_path, capsys):
    """A real (tiny) ensemble: redirected 'train' writes plain epoch lines, never tqdm's
    carriage returns; with -q nothing at all."""
    argv = ["train", "--kind", "classical", "--modes", "1", "--seeds", "1", "--epochs", "20",
            "--no-figures"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0  # the old spelling still works
    err = capsys.readouterr().err
    assert "\r" not in err
    epochs = re.findall(r"^train: epoch (\d+)/20  loss [\d.]+  acc [\d.]+  .*elapsed .*eta",
                        err, re.M)
    assert 3 <= len(epochs) <= 10  # about every tenth, not every epoch
    assert re.search(r"^train: 1/1 runs done \(classical-M1-L1-s0\)  elapsed", err, re.M)
    assert main([*argv, "-o", str(tmp_path / "b"), "-q"]) == 0
    assert capsys.readouterr() == ("", "")


def test_redirected_noise_logs_a_line_per_curve_and_quiet_nothing(tmp_path, capsys):
    """Issue 14, Why 7 for ``noise``: untrained classical records (no training), two curves;
    redirected, one plain line per finished curve and no carriage return; -q: nothing."""
    import jax

    from hybridcv.models.network import init_params
    from hybridcv.models.spec import ClassicalSpec
    from hybridcv.records import tree_to_lists, write_record
    from hybridcv.train import TrainConfig

    spec = ClassicalSpec(1, 1)
    for seed in (0, 1):
        params = tree_to_lists(init_params(spec, jax.random.PRNGKey(seed), None))
        acc = [0.25, 0.5 + seed / 10]
        rec = {"record_version": 1, "spec": spec.to_dict(), "a_max": None,
               "train_config": TrainConfig(epochs=1).to_dict(), "n_params": spec.n_params,
               "seed": seed, "metrics": {"train_acc": acc, "val_acc": acc, "train_loss": [1, 1],
                                         "val_loss": [1, 1], "min_trace": [1.0, 1.0]},
               "max_val_acc": acc[1], "final_val_acc": acc[1], "final_train_acc": acc[1],
               "initial_params": params, "params": params}
        rec["run_id"] = record_run_id(rec)
        write_record(tmp_path / "runs-folder", rec)
    argv = ["noise", str(tmp_path / "runs-folder"), "--bits-min", "1", "--bits-max", "4",
            "--bits-step", "3", "--draws", "2", "--no-figures", "--select", "best"]
    assert main([*argv, "--out", str(tmp_path / "n1")]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err
    assert re.search(r"^noise: 1/1 curves done \(classical/all\)  elapsed \d:\d\d:\d\d  eta",
                     err, re.M), err
    assert main([*argv, "-o", str(tmp_path / "n2"), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main([*argv, "-o", str(tmp_path / "n3"), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert [(c["kind"], c["group"]) for c in got["curves"]] == [("classical", "all")]


def test_progress_lines_are_throttled(monkeypatch, capsys):
    from hybridcv.sweep import progress

    clock = [0.0]
    monkeypatch.setattr(progress, "_now", lambda: clock[0])
    bar = progress.ProgressBar(200, 0, "lines", desc="t", unit="epoch")
    for i in range(1, 200):
        clock[0] += 0.01
        bar.set(i, f"epoch {i}/200")
    clock[0] += 100  # a long quiet stretch: a line after LINE_INTERVAL_S even without a tenth
    bar.set(199.5)
    bar.done(200, "all")
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 9 + 1 + 1  # 20, 40, ... 180; the long stretch; done
    assert lines[0] == "t: epoch 20/200  20/200 epochs (10%)  elapsed 0:00:00  eta 0:00:02"
    assert lines[-1].startswith("t: 200/200 epochs done (all)  elapsed 0:01:42  eta 0:00:00")
    assert progress.progress_mode(None, open(__file__)) == "lines"  # a file is no terminal
    assert progress.progress_mode(False) == "off" and progress.progress_mode(True) == "bar"
    with pytest.raises(ValueError, match="'sometimes'"):
        progress.progress_mode("sometimes")


def test_nothing_below_sweep_imports_tqdm():
    below = ("fock", "models", "records", "train", "noise", "io.py", "data.py")
    src = ROOT / "src" / "hybridcv"
    for name in below:
        for f in ([src / name] if name.endswith(".py") else (src / name).rglob("*.py")):
            assert "tqdm" not in f.read_text(encoding="utf-8"), f
    for f in (src / "cli").glob("*.py"):  # the CLI draws progress through sweep.progress
        assert "import tqdm" not in f.read_text() and "from tqdm" not in f.read_text(), f


# ---- Parquet and the device --------------------------------------------------------------------
def test_pyarrow_is_a_core_dependency_and_parquet_the_default():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert any(d.startswith("pyarrow") for d in meta["dependencies"])
    assert "parquet" in meta["optional-dependencies"]  # old instructions keep working
    from hybridcv.cli.sweep_cmd import register

    sub = argparse.ArgumentParser().add_subparsers()
    sweep = register(sub)
    collect = next(a for a in sweep._actions if isinstance(a, argparse._SubParsersAction)
                   ).choices["collect"]
    assert collect.get_default("format") == "parquet,csv"


def test_device_names_are_readable():
    from hybridcv.records import device_name, format_device, readable_device

    assert device_name() == "cpu"  # the test machine's JAX default device
    assert format_device("gpu", "NVIDIA H100 80GB HBM3") == "gpu (NVIDIA H100 80GB HBM3)"
    assert format_device("cpu", "cpu") == "cpu" and format_device("tpu", "") == "tpu"
    assert readable_device("cpu:cpu") == "cpu"  # records written before
    assert readable_device("gpu:NVIDIA A100") == "gpu (NVIDIA A100)"
    assert readable_device("cpu") == "cpu" and readable_device(None) is None
