"""Variant runs against baseline runs of the same size (``hybridcv sensitivity``)."""

from __future__ import annotations

import hashlib
import json
import math

import pytest

from hybridcv.analysis.sensitivity import sensitivity_markdown, sensitivity_rows
from hybridcv.cli.app import main
from hybridcv.records import write_record


def rec(name, acc, kind="hybrid", modes=2, layers=1, cutoff=11, status=None):
    spec = {"kind": kind, "modes": modes, "layers": layers}
    if kind == "hybrid":
        spec["cutoff"] = cutoff
    rid = hashlib.sha256(name.encode()).hexdigest()[:16]  # a run id is 16 hex digits
    r = {"run_id": rid, "spec": spec, "seed": 0, "max_val_acc": acc,
         "metrics": {"val_acc": [0.25, acc]}}
    if status:
        r["status"] = status
    return r


BASE = [rec("b1", 0.80), rec("b2", 0.82), rec("b3", 0.60), rec("c1", 0.75, "classical"),
        rec("x1", 0.9, cutoff=5)]
VARIANT = [rec("v1", 0.85), rec("v2", 0.87), rec("v3", 0.89), rec("v4", 0.50),
           rec("v5", 0.2, status="diverged")]


def test_rows_by_hand():
    (row,) = sensitivity_rows(BASE, {"v": VARIANT})
    assert row["network"] == "hybrid M2 L1 c11"
    assert (row["runs"], row["baseline_runs"]) == (4, 3)  # the diverged run is left out
    assert row["share_well"] == 0.75 and row["baseline_share_well"] == pytest.approx(2 / 3)
    assert row["well_mean"] == pytest.approx(0.87) and row["well_sd"] == pytest.approx(0.02)
    assert row["baseline_well_mean"] == pytest.approx(0.81)
    assert row["difference"] == pytest.approx(0.06)
    # Welch by hand: se^2 = 0.02^2/3 + 0.0141421^2/2, t = 0.06 / se = 3.928, Welch-Satterthwaite
    # df = se^4 / ((0.02^2/3)^2/2 + (0.0141421^2/2)^2/1) = 2.88; p = 2 P(T_df > t)
    from scipy.stats import t as student_t

    va, vb = 0.02**2 / 3, 0.0002 / 2
    t, df = 0.06 / math.sqrt(va + vb), (va + vb) ** 2 / (va**2 / 2 + vb**2 / 1)
    assert (round(t, 3), round(df, 2)) == (3.928, 2.88)
    assert row["welch_p"] == pytest.approx(2 * student_t.sf(t, df), rel=1e-6)
    # Fisher: [[3, 1], [2, 1]] -> p = 1 (the table is as likely as it gets)
    assert row["fisher_p"] == pytest.approx(1.0)
    assert row["paper"] == 0.85 and row["toward_paper"] is True  # 0.87 is 0.02 off, 0.81 0.04
    text = sensitivity_markdown([row])
    assert "| v | hybrid M2 L1 c11 | 4 (3) | 75 % (67 %) | 1 | 0.870 ± 0.020 |" in text


def test_toward_paper_and_missing_baseline():
    (row,) = sensitivity_rows(BASE, {"v": [rec("v1", 0.74), rec("v2", 0.76)]})
    assert row["toward_paper"] is False  # 0.75 is further from 0.85 than 0.81
    (row,) = sensitivity_rows(BASE, {"v": [rec("v1", 0.9, cutoff=5)]})
    assert row["paper"] is None and row["toward_paper"] is None
    with pytest.raises(ValueError, match=r"the baseline has no hybrid M3 L1 c11 runs"):
        sensitivity_rows(BASE, {"v": [rec("v1", 0.9, modes=3)]})


def test_cli(tmp_path, capsys):
    for name, recs in (("base", BASE), ("var", VARIANT)):
        d = tmp_path / name
        for r in recs:
            write_record(d, {**r, "record_version": 2})
    (tmp_path / "var" / "study.json").write_text(json.dumps({"name": "my-variant"}))
    out = tmp_path / "out"
    assert main(["sensitivity", str(tmp_path / "base"), str(tmp_path / "var"), "-o",
                 str(out)]) == 0
    assert "| my-variant | hybrid M2 L1 c11 | 4 (3) |" in capsys.readouterr().out
    rows = json.loads((out / "sensitivity.json").read_text())["rows"]
    assert rows[0]["variant"] == "my-variant"
    assert main(["sensitivity", str(tmp_path / "base"), str(tmp_path / "var"),
                 str(tmp_path / "var")]) == 2
    assert "two variants share a name" in capsys.readouterr().err
