"""Paths come from the user, never from file contents (issue 26, the HIGH finding): a run id, a
study name or an export manifest read from a file can never make hybridcv write or read outside
the folder it was given. Each test is one attack of the issue; each fails on the code before the
fix (commit 2ec4e93), where the first wrote <path>.json outside the study folder."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from hybridcv.cli.app import main
from hybridcv.records import (
    check_run_id,
    read_record,
    record_path,
    upgrade,
    write_bundle,
    write_record,
)

V1 = Path(__file__).resolve().parent / "data" / "records_v1"
HYBRID_V1 = V1 / "runs" / "e0d392755ba06f92.json"


def _errors(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


def _record() -> dict:
    return upgrade(json.loads(HYBRID_V1.read_text()))


@pytest.mark.parametrize("rid", ["../../x", "/abs/path/x", "x/../../E", "..", "",
                                 "0123456789abcdef\n", "0123456789ABCDEF", "0123456789abcde"])
def test_a_run_id_is_sixteen_hex_digits_and_never_a_path(tmp_path, rid):
    with pytest.raises(ValueError, match="is not a run id"):
        check_run_id(rid)
    with pytest.raises(ValueError, match="is not a run id"):
        record_path(tmp_path, rid)
    rec = _record()
    rec["run_id"] = rid
    with pytest.raises(ValueError):
        write_record(tmp_path / "study", rec)
    assert _files(tmp_path) == set()


@pytest.mark.parametrize("rid", ["../../x", "/abs/path/x"])
def test_restore_never_writes_outside_the_study_folder(tmp_path, capsys, rid):
    """The attack: a bundle whose record says run_id ../../x (or an absolute path) wrote
    <that>.json, replacing a file of the user's; now the bundle is refused, naming the line."""
    victim = tmp_path / "x.json"
    victim.write_text('{"mine": true}')
    rec = _record()
    rec["run_id"] = rid if not rid.startswith("/") else str(tmp_path / "x")
    bundle = tmp_path / "evil.jsonl.gz"
    write_bundle(bundle, [rec])
    before = _files(tmp_path)
    out = tmp_path / "a" / "b"
    assert main(["sweep", "restore", str(bundle), "-o", str(out)]) == 2
    err = _errors(capsys)
    assert "evil.jsonl.gz:2" in err and "not a run id" in err
    assert _files(tmp_path) == before and victim.read_text() == '{"mine": true}'


def test_a_bundle_record_that_is_not_its_run_is_refused(tmp_path, capsys):
    rec = _record()
    rec["seed"] = 7  # its contents now hash to another run
    bundle = tmp_path / "swapped.jsonl.gz"
    write_bundle(bundle, [rec])
    assert main(["sweep", "restore", str(bundle), "-o", str(tmp_path / "s")]) == 2
    err = _errors(capsys)
    assert "swapped.jsonl.gz:2" in err and "its contents are run" in err
    assert not (tmp_path / "s" / "runs").exists()


def test_a_bundle_with_a_run_twice_is_refused(tmp_path, capsys):
    rec = _record()
    bundle = tmp_path / "twice.jsonl.gz"
    write_bundle(bundle, [rec, dict(rec)])
    assert main(["report", str(bundle), "-o", str(tmp_path / "r")]) == 2
    assert f"run {rec['run_id']} is in it twice (lines 2 and 3)" in _errors(capsys)


def test_export_without_output_never_leaves_the_working_directory(tmp_path, capsys,
                                                                  monkeypatch):
    rec = json.loads(HYBRID_V1.read_text())
    rec["run_id"] = "x/../../E"
    src = tmp_path / "w" / "rec.json"
    src.parent.mkdir()
    src.write_text(json.dumps(rec))
    monkeypatch.chdir(src.parent)
    assert main(["export", str(src), "--format", "blackbird"]) == 2
    assert "not a run id" in _errors(capsys)
    assert _files(tmp_path) == {src}
    with pytest.raises(ValueError, match="not a run id"):
        read_record(src)


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "-x", "a/b", "a\n"])
def test_a_study_name_never_names_a_path(tmp_path, capsys, name):
    study = tmp_path / "s.toml"
    study.write_text(f'name = {json.dumps(name)}\n[[group]]\nkind = "classical"\nmodes = 1\n'
                     'layers = 1\nseeds = 1\n')
    assert main(["sweep", "run", str(study), "--dry-run"]) == 2
    assert "name" in _errors(capsys)


def test_restore_refuses_a_manifest_study_name_that_is_a_path(tmp_path, capsys, monkeypatch):
    rec = _record()
    bundle = tmp_path / "b.jsonl.gz"
    write_bundle(bundle, [rec], header={"manifest": {"study": {"name": "../../outside"}}})
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "restore", str(bundle)]) == 2
    assert "is not a study name" in _errors(capsys)
    assert _files(tmp_path) == {bundle}


def _export(tmp_path) -> Path:
    out = tmp_path / "exp"
    assert main(["export", str(HYBRID_V1), "--format", "pennylane", "-o", str(out), "-q"]) == 0
    return out


@pytest.mark.parametrize("target", ["../secret.txt", "/etc/passwd", "sub/classical.npz",
                                    ".hidden.npz", None, 7])
def test_import_reads_only_files_of_its_folder(tmp_path, capsys, target):
    out = _export(tmp_path)
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP SECRET FIRST LINE\n")
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["files"]["cv_layers"] = target if target != "../secret.txt" else os.path.relpath(
        secret, out)
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert main(["import", str(out)]) == 2
    err = _errors(capsys)
    assert "files.cv_layers" in err and "TOP SECRET" not in err


@pytest.mark.parametrize("manifest", ["[]", "null", '{"format": "pennylane"}'])
def test_import_of_a_broken_manifest_is_one_line(tmp_path, capsys, manifest):
    out = _export(tmp_path)
    (out / "manifest.json").write_text(manifest)
    assert main(["import", str(out)]) == 2
    assert "manifest" in _errors(capsys)


# ---- only regular files are read: a FIFO or a device never blocks a reader (HG4) ---------------
def _with_alarm(fn, seconds: int = 20):
    import signal

    def hang(*_):
        raise TimeoutError("the reader blocked")

    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(seconds)
    try:
        return fn()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_record_that_is_a_fifo_or_a_device_is_named_not_read(tmp_path, capsys, kind):
    runs = tmp_path / "study" / "runs"
    runs.mkdir(parents=True)
    target = runs / HYBRID_V1.name
    if kind == "fifo":
        os.mkfifo(target)
    else:
        target.symlink_to("/dev/zero")
    with pytest.raises(ValueError, match="not a regular file"):
        _with_alarm(lambda: read_record(target))
    code = _with_alarm(lambda: main(["report", str(tmp_path / "study"), "-o",
                                     str(tmp_path / "rep"), "--quiet"]))
    err = _errors(capsys)
    assert code == 2 and str(target) in err and "not a regular file" in err
    assert not (tmp_path / "rep").exists()


@pytest.mark.parametrize("reader", ["bundle", "circuit", "study"])
def test_input_files_that_are_fifos_are_refused(tmp_path, capsys, reader):
    fifo = tmp_path / {"bundle": "r.jsonl.gz", "circuit": "c.json", "study": "s.toml"}[reader]
    os.mkfifo(fifo)
    argv = {"bundle": ["report", str(fifo), "-o", str(tmp_path / "out")],
            "circuit": ["simulate", str(fifo)],
            "study": ["sweep", "run", str(fifo), "-o", str(tmp_path / "out"), "--dry-run"]}
    code = _with_alarm(lambda: main(argv[reader] + ["--quiet"]))
    err = _errors(capsys)
    assert code == 2 and "not a regular file" in err and err.count("\n") == 1, err
