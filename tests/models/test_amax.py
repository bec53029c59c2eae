"""The a_max trace-threshold search (docs/method.md §5)."""

from __future__ import annotations

import json

import pytest

from hybridcv.models.amax import find_a_max, initial_guess


def test_initial_guesses_match_the_authors_code():
    assert [initial_guess(c) for c in (5, 8, 11)] == [1.14, 1.71, 2.19]


def test_search_is_deterministic_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path))
    a = find_a_max(2, 1, 5, seed=0)
    # docs/method.md §5 sanity band for M=2, L=1, cutoff 5: 0.22-0.23; the search moves in
    # steps of guess/200 = 0.0057 from 1.14
    assert 0.21 < a < 0.24
    assert abs((1.14 - a) / (1.14 / 200) - round((1.14 - a) / (1.14 / 200))) < 1e-3
    table = json.loads((tmp_path / "amax.json").read_text())
    assert list(table.values()) == [a]
    # cached: a poisoned cache value is returned as is
    key = next(iter(table))
    (tmp_path / "amax.json").write_text(json.dumps({key: 0.123}))
    assert find_a_max(2, 1, 5, seed=0) == 0.123
    assert find_a_max(2, 1, 5, seed=0, cache=False) == a


def test_bad_threshold():
    with pytest.raises(ValueError, match="threshold"):
        find_a_max(2, 1, 5, threshold=1.5, cache=False)
