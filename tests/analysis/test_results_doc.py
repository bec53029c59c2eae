"""docs/results.md's study tables are the report's tables of the shipped study file.

The study section of docs/results.md quotes tables of ``tables.md``, which ``hybridcv report
data/studies/paper.jsonl.gz`` writes. This test recomputes those tables from the shipped file
(:func:`hybridcv.analysis.report.study_tables`, the report's own code, without the figures) and
checks that every table of the section is one of them: the same header, and every row found in
that table (a quoted table may leave rows out, never change one). A re-collected study file
therefore fails here until the page is regenerated from it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridcv.analysis.report import study_tables, tables_markdown
from hybridcv.sweep.results import collect_table

ROOT = Path(__file__).resolve().parents[2]
STUDY_FILE = ROOT / "data" / "studies" / "paper.jsonl.gz"
PAGE = ROOT / "docs" / "results.md"
SECTION = "## The paper's study"


def md_tables(text: str) -> list[list[str]]:
    """The Markdown tables of ``text``: each a list of its lines (header first), without the
    ``|---|`` separator line."""
    tables, current = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            if not set(line) <= set("|-: "):
                current.append(line.strip())
        elif current:
            tables.append(current)
            current = []
    return tables


def study_section(page: str) -> str:
    start = page.index(SECTION)
    end = page.find("\n## ", start + len(SECTION))
    return page[start:end if end >= 0 else None]


def test_md_tables_reads_headers_and_rows() -> None:
    text = "x\n| a | b |\n|---|---|\n| 1 | 2 |\n\n| c |\n|---|\n| 3 |\n| 4 |\ny"
    assert md_tables(text) == [["| a | b |", "| 1 | 2 |"], ["| c |", "| 3 |", "| 4 |"]]


@pytest.fixture(scope="module")
def report_tables() -> list[list[str]]:
    if not STUDY_FILE.exists():
        pytest.fail(f"{STUDY_FILE} is missing (the shipped study is part of the repository)")
    return md_tables(tables_markdown(study_tables(collect_table(STUDY_FILE))))


def test_every_study_table_of_the_page_is_a_report_table(report_tables) -> None:
    quoted = md_tables(study_section(PAGE.read_text(encoding="utf-8")))
    assert len(quoted) >= 5, "the study section quotes the report's tables"
    for table in quoted:
        header, rows = table[0], table[1:]
        same = [t for t in report_tables if t[0] == header]
        assert same, (f"docs/results.md: no table of `hybridcv report {STUDY_FILE.name}` has the "
                      f"header {header!r}")
        missing = [r for r in rows if not any(r in t[1:] for t in same)]
        assert not missing, ("docs/results.md quotes rows that `hybridcv report "
                             f"data/studies/{STUDY_FILE.name}` does not give (regenerate the "
                             f"page from the shipped file): {missing[:3]}")
