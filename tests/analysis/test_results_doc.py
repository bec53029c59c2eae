"""docs/results.md's study tables are the report's tables of the shipped study files.

Each study section of docs/results.md quotes tables of ``tables.md``, which ``hybridcv report
data/studies/NAME.jsonl.gz`` writes: the paper's study section those of ``paper.jsonl.gz``, the
316-parameter section those of ``question-316.jsonl.gz``. This test recomputes those tables from
the shipped file (:func:`hybridcv.analysis.report.study_tables`, the report's own code, without
the figures) and checks that every table of the section is one of them: the same header, and
every row found in that table (a quoted table may leave rows out, never change one). A
re-collected study file therefore fails here until the page is regenerated from it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridcv.analysis.report import study_tables, tables_markdown
from hybridcv.sweep.results import collect_table

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ROOT / "data" / "studies"
PAGE = ROOT / "docs" / "results.md"
#: the page's section (the start of its heading) -> the shipped study file its tables are from
SECTIONS = {"## The paper's study": "paper.jsonl.gz",
            "## The 316-parameter question at cutoff 8": "question-316.jsonl.gz"}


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


def study_section(page: str, heading: str) -> str:
    """The section of ``page`` whose heading starts with ``heading``, up to the next ``## ``."""
    start = page.index("\n" + heading) + 1
    end = page.find("\n## ", start + len(heading))
    return page[start:end if end >= 0 else None]


def test_md_tables_reads_headers_and_rows() -> None:
    text = "x\n| a | b |\n|---|---|\n| 1 | 2 |\n\n| c |\n|---|\n| 3 |\n| 4 |\ny"
    assert md_tables(text) == [["| a | b |", "| 1 | 2 |"], ["| c |", "| 3 |", "| 4 |"]]


def report_tables(name: str) -> list[list[str]]:
    path = STUDIES / name
    if not path.exists():
        pytest.fail(f"{path} is missing (the shipped studies are part of the repository)")
    return md_tables(tables_markdown(study_tables(collect_table(path))))


@pytest.mark.parametrize("heading,name", SECTIONS.items())
def test_every_study_table_of_the_page_is_a_report_table(heading, name) -> None:
    quoted = md_tables(study_section(PAGE.read_text(encoding="utf-8"), heading))
    assert len(quoted) >= 2, "the study section quotes the report's tables"
    tables = report_tables(name)
    for table in quoted:
        header, rows = table[0], table[1:]
        same = [t for t in tables if t[0] == header]
        assert same, (f"docs/results.md: no table of `hybridcv report data/studies/{name}` has "
                      f"the header {header!r}")
        missing = [r for r in rows if not any(r in t[1:] for t in same)]
        assert not missing, ("docs/results.md quotes rows that `hybridcv report "
                             f"data/studies/{name}` does not give (regenerate the page from the "
                             f"shipped file): {missing[:3]}")
