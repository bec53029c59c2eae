"""Files and the cache directory (hybridcv.io): atomic JSON, named read errors, a cache that the
user can move and that says when it is written."""

from __future__ import annotations

import json
import logging

import pytest

from hybridcv.cli.app import main
from hybridcv.io import (
    cache_dir,
    read_cache_table,
    read_json,
    write_cache_entry,
    write_json_atomic,
)


def test_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", "")
    assert cache_dir().parts[-2:] == (".cache", "hybridcv")


def test_cache_entries_are_written_atomically_and_logged(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path))
    with caplog.at_level(logging.INFO, logger="hybridcv"):
        path = write_cache_entry("t.json", "k1", 0.5)
    assert path == tmp_path / "t.json" and read_cache_table("t.json") == {"k1": 0.5}
    assert "k1 = 0.5" in caplog.text and str(path) in caplog.text
    write_cache_entry("t.json", "k2", 2)
    assert json.loads(path.read_text()) == {"k1": 0.5, "k2": 2}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


def test_unwritable_cache_warns_and_goes_on(tmp_path, monkeypatch, caplog):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(blocker / "sub"))
    with caplog.at_level(logging.WARNING, logger="hybridcv"):
        assert write_cache_entry("t.json", "k", 1) is None
    assert "could not write the cache" in caplog.text and "HYBRIDCV_CACHE_DIR" in caplog.text


def test_read_json_names_the_file(tmp_path):
    p = write_json_atomic(tmp_path / "a" / "x.json", {"a": [1, 2]})
    assert read_json(p) == {"a": [1, 2]}
    p.write_text("{")
    with pytest.raises(ValueError, match=r"x.json.*not valid JSON"):
        read_json(p)


def test_the_cli_says_where_the_a_max_cache_is_written(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path))
    assert main(["amax", "--modes", "1", "--layers", "1", "--cutoff", "3"]) == 0
    err = capsys.readouterr().err
    assert "hybridcv: cached M1-L1-c3-seed0" in err and str(tmp_path / "amax.json") in err
    assert main(["amax", "--modes", "1", "--layers", "1", "--cutoff", "3"]) == 0
    assert "cached" not in capsys.readouterr().err  # read from the cache, nothing written


# ---- every output atomic, with the umask's permissions ------------------------------------------
def _tracking_replace(monkeypatch) -> list[tuple[str, str]]:
    """Record every ``os.replace`` (source name, destination path) and perform it."""
    import os

    moves: list[tuple[str, str]] = []
    real = os.replace

    def replace(src, dst, *a, **k):
        moves.append((os.path.basename(src), os.path.abspath(dst)))
        return real(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", replace)
    return moves


def _files(folder) -> list[str]:
    import os

    return sorted(os.path.abspath(p) for p in folder.rglob("*") if p.is_file())


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    from hybridcv.io import atomic_output, write_text_atomic

    target = write_text_atomic(tmp_path / "result.json", "old\n")
    with pytest.raises(OSError, match="No space left"), atomic_output(target) as tmp:
        tmp.write_text("half of the new res")
        raise OSError(28, "No space left on device")  # a full disk, mid-write
    assert target.read_text() == "old\n" and _files(tmp_path) == [str(target)]


def test_every_kind_of_output_is_renamed_into_place(tmp_path, monkeypatch):
    """CSV, Parquet, Markdown, PNG, SVG and HTML (a report), a records bundle, npz and Blackbird
    (an export) and CSV rows: each lands by a rename from a temporary file of its folder."""
    import pandas as pd

    from fakes import network_record
    from hybridcv.analysis.report import write_report
    from hybridcv.export.bundle import export_record
    from hybridcv.io import write_csv_rows
    from hybridcv.models.spec import HybridSpec
    from hybridcv.records import write_bundle
    from hybridcv.sweep.results import write_table

    moves = _tracking_replace(monkeypatch)
    rows = [{"kind": "classical", "modes": 1, "layers": 1, "n_params": 9, "cutoff": None,
             "seed": s, "max_val_acc": a, "final_val_acc": a, "run_id": f"c{s}"}
            for s, a in enumerate([0.8, 0.7, 0.3])]
    write_report(pd.DataFrame(rows), tmp_path / "report", title="atomic")
    write_table(pd.DataFrame(rows), tmp_path / "tables" / "runs", ("csv", "parquet"))
    write_csv_rows(tmp_path / "rows.csv", rows)
    rec = network_record(HybridSpec(modes=1, layers=1, cutoff=3), 0, 0.5, 0.2)
    write_bundle(tmp_path / "b.jsonl.gz", [rec])
    export_record(rec, "blackbird", tmp_path / "export")
    export_record(rec, "pennylane", tmp_path / "export-pl")
    written = _files(tmp_path)
    kinds = {p.rsplit(".", 1)[1] for p in written}
    assert {"csv", "parquet", "md", "png", "svg", "html", "gz", "npz", "xbb", "txt",
            "json"} <= kinds
    renamed = {dst: src for src, dst in moves}
    for path in written:
        assert path in renamed, f"{path} was written in place"
        assert renamed[path].startswith(".tmp-"), renamed[path]


def test_outputs_honour_the_umask(tmp_path):
    import os
    import stat

    from hybridcv.io import write_json_atomic, write_text_atomic

    old = os.umask(0o002)
    try:
        import hybridcv.io as io_mod

        io_mod._UMASK = None  # read it again
        a = write_json_atomic(tmp_path / "record.json", {"x": 1})
        b = write_text_atomic(tmp_path / "table.md", "x")
    finally:
        os.umask(old)
        io_mod._UMASK = None
    assert stat.S_IMODE(a.stat().st_mode) == 0o664 and stat.S_IMODE(b.stat().st_mode) == 0o664


def test_stale_temporary_files_are_removed_young_ones_kept(tmp_path):
    import os
    import time

    from hybridcv.io import STALE_TEMP_S, remove_stale_temps

    old, young = tmp_path / ".tmp-abc-x.json", tmp_path / ".tmp-def-y.json"
    other = tmp_path / "r.json"
    for p in (old, young, other):
        p.write_text("{}")
    past = time.time() - STALE_TEMP_S - 10
    os.utime(old, (past, past))
    os.utime(other, (past, past))
    assert remove_stale_temps(tmp_path) == 1
    assert not old.exists() and young.exists() and other.exists()
