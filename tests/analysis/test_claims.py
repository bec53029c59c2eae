"""The paper's claims judged on a study (hybridcv.analysis.claims): the verdict rules on hand
cases, the numbers of networks A and B on a hand-made study, the claims block of a page, and
``hybridcv claims``."""

from __future__ import annotations

import math

import pytest

from fakes import fake_records
from hybridcv.analysis.claims import (
    BEGIN,
    END,
    claims_block,
    judge,
    level_verdict,
    order_verdict,
    render,
    with_claims_block,
)
from hybridcv.models.spec import ClassicalSpec, HybridSpec
from hybridcv.sweep.results import records_table
from hybridcv.train import Run, TrainConfig


def test_level_verdict_is_the_paper_inside_our_interval() -> None:
    assert level_verdict(0.85, 0.84, 0.87) == "reproduced"
    assert level_verdict(0.85, 0.85, 0.87) == "reproduced"  # the ends belong to the interval
    assert level_verdict(0.85, 0.79, 0.82) == "not reproduced"
    assert level_verdict(0.85, math.nan, 0.9) == "not measured"


def test_order_verdict_needs_the_sign_then_the_test() -> None:
    assert order_verdict(0.03, 0.01) == "reproduced"
    assert order_verdict(0.03, 0.08) == "in direction only"
    assert order_verdict(0.03, math.nan) == "in direction only"
    assert order_verdict(-0.01, 0.001) == "not reproduced"
    assert order_verdict(0.0, 0.001) == "not reproduced"
    assert order_verdict(math.nan, 0.01) == "not measured"


def _study(accs: dict) -> list[dict]:
    """Records of network A (cutoff 11) and B with the given maximum validation accuracy per
    seed (epoch 0 at 0.25, every later epoch at the value)."""
    recs = []
    config = TrainConfig(epochs=3)
    for spec, values in ((HybridSpec(2, 1, 11, a_max=0.4), accs["a"]),
                         (ClassicalSpec(2, 1), accs["b"])):
        for rec, acc in zip(fake_records(Run(spec, config), seeds=range(len(values))), values,
                            strict=True):
            rec["metrics"]["val_acc"] = [0.25] + [acc] * 3
            rec["max_val_acc"] = rec["final_val_acc"] = acc
            recs.append(rec)
    return recs


def test_networks_a_and_b_by_hand() -> None:
    # A: 240, 255, 210 and 270 of 300 correct: three well trained (mean 0.85), one below
    # B: 225 and 240 well trained (mean 0.775), 180 and 75 below 0.72, 75 of them failed
    # (<= 0.30): "below" holds the failed runs, as the paper's 50 % holds its 4.2 %
    recs = _study({"a": [0.80, 0.85, 0.70, 0.90], "b": [0.75, 0.60, 0.25, 0.80]})
    j = judge(records_table(recs), recs)
    a, b = j["network_ab"]["a11"], j["network_ab"]["b"]
    assert (a["runs"], a["well_trained"], a["below"]) == (4, 3, 1)
    assert a["mean_well"] == pytest.approx(0.85)
    assert a["share_below"] == pytest.approx(0.25)
    assert (b["runs"], b["well_trained"], b["below"], b["diverged"]) == (4, 2, 2, 0)
    assert b["share_failed"] == pytest.approx(0.25)
    assert b["mean_well"] == pytest.approx(0.775)
    # the exact Clopper-Pearson interval of 1 of 4: [0.0063, 0.8059]
    assert a["below_low"] == pytest.approx(0.00631, abs=1e-4)
    assert a["below_high"] == pytest.approx(0.80588, abs=1e-4)
    # claim 1: 3 of 4 hybrids and 2 of 4 classical nets well trained
    c1 = j["claim1"]
    assert (c1["hybrid_well"], c1["hybrid_runs"], c1["classical_well"]) == (3, 4, 2)
    # the exemplary runs are the upper medians: A's 0.85 (seed 1), B's 0.75 (seed 0)
    assert j["exemplary"]["a"]["max"] == pytest.approx(0.85)
    assert j["exemplary"]["b"]["max"] == pytest.approx(0.75)


def test_the_threshold_is_on_integer_counts() -> None:
    # 216/300 stored as 0.720000029 is not above 0.72; 217/300 is
    recs = _study({"a": [0.720000029, 217 / 300], "b": [0.8, 0.8]})
    a = judge(records_table(recs), recs)["network_ab"]["a11"]
    assert (a["well_trained"], a["below"]) == (1, 1)


def test_render_names_both_studies_and_their_verdicts() -> None:
    recs = _study({"a": [0.84, 0.86, 0.85, 0.87], "b": [0.78, 0.80, 0.79, 0.81]})
    j = judge(records_table(recs), recs)
    text = render(j, j)
    assert text.count("reproduced") >= 4
    assert "| A at cutoff 11: runs | 29 | 4 | 4 |" in text
    assert "### Claim 3" in text and "### The truncated state's trace" in text


def test_the_claims_block_of_a_page() -> None:
    page = f"intro\n\n{BEGIN}\nold\n{END}\n\nafter\n"
    assert claims_block(page) == "old"
    new = with_claims_block(page, "new\nlines\n")
    assert claims_block(new) == "new\nlines"
    assert new.startswith("intro\n\n") and new.endswith(f"{END}\n\nafter\n")
    with pytest.raises(ValueError, match="no claims block"):
        claims_block("no markers here")
    with pytest.raises(ValueError, match="no claims block"):
        claims_block(f"{END} before {BEGIN}")


def test_claims_cli_rewrites_a_page_and_names_a_missing_study(tmp_path, capsys) -> None:
    from hybridcv.cli.app import main
    from hybridcv.records import write_bundle

    recs = _study({"a": [0.80, 0.85, 0.70, 0.90], "b": [0.75, 0.60, 0.25, 0.80]})
    bundle = tmp_path / "s.jsonl.gz"
    write_bundle(bundle, recs)
    page = tmp_path / "page.md"
    page.write_text(f"# page\n{BEGIN}\n{END}\n")
    assert main(["claims", str(bundle), str(bundle), "--into", str(page)]) == 0
    block = claims_block(page.read_text())
    assert "| A at cutoff 11: runs | 29 | 4 | 4 |" in block
    capsys.readouterr()
    assert main(["claims", str(bundle), str(bundle), "--json"]) == 0
    import json

    judged = json.loads(capsys.readouterr().out)
    assert judged["text"]["network_ab"]["a11"]["well_trained"] == 3
    assert main(["claims", str(tmp_path / "nope.jsonl.gz"), str(bundle)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("hybridcv: ") and "nope.jsonl.gz" in err[-1]
