"""Files and the cache directory (hybridcv.io): atomic JSON, named read errors, a cache that the
user can move and that says when it is written."""

from __future__ import annotations

import json
import logging

import pytest

from hybridcv.cli.main import main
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
