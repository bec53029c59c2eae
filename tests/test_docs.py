"""Every Python example in README.md and docs/*.md runs (issue 14: "every example in both is
executed by the test suite").

Each file's ```` ```python ```` blocks run in order in one namespace (a page is a tour: later
blocks use what earlier ones built), with the working directory and the hybridcv cache in a
temporary folder. A block that cannot run here is marked by the line
``<!-- docs-test: skip REASON -->`` right before its fence: today only the Strawberry Fields and
PennyLane programs that docs/migrating.md ports, shown beside their hybridcv versions (neither
tool is installed); :func:`test_only_other_tools_code_is_skipped` keeps it so. A fence that
looks like Python under another name (``py``, ``python3``, ``pycon``) is an error, so that no
example escapes the check by its spelling.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SKIP = re.compile(r"<!--\s*docs-test:\s*skip\b.*-->")
FENCE = re.compile(r"^(\s*)```(\S*)\s*$")
PYTHONISH = {"py", "python3", "pycon", "py3", "ipython", "Python"}


class Block(NamedTuple):
    line: int  # 1-based line of the opening fence
    code: str
    skip: bool


def python_blocks(path: Path) -> list[Block]:
    """The ```` ```python ```` blocks of a Markdown file, with their line and skip mark."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, lang = m.groups()
        if lang in PYTHONISH:
            raise AssertionError(f"{path.name}:{i + 1}: fence ```{lang}: write ```python so the "
                                 "example is run by tests/test_docs.py (or use a non-Python "
                                 "fence such as ```text)")
        end = next((j for j in range(i + 1, len(lines))
                    if lines[j].strip() == "```"), None)
        if end is None:
            raise AssertionError(f"{path.name}:{i + 1}: unclosed code fence")
        if lang == "python":
            skip = i > 0 and bool(SKIP.search(lines[i - 1]))
            body = "\n".join(line[len(indent):] for line in lines[i + 1:end])
            blocks.append(Block(i + 1, body + "\n", skip))
        i = end + 1
    return blocks


def test_the_tour_pages_have_examples() -> None:
    """README's "Use it from Python" and docs/library.md hold examples that run (a changed
    fence must not make the check vacuous)."""
    readme = [b for b in python_blocks(ROOT / "README.md") if not b.skip]
    library = [b for b in python_blocks(ROOT / "docs" / "library.md") if not b.skip]
    assert len(readme) >= 1 and len(library) >= 8
    assert "make_step" in readme[0].code and "HybridSpec" in readme[0].code


def skip_reasons(path: Path) -> list[str]:
    """The REASON of every ``<!-- docs-test: skip REASON -->`` mark of a Markdown file."""
    return [m.group(1).strip() for m in re.finditer(r"<!--\s*docs-test:\s*skip\b(.*?)-->",
                                                    path.read_text(encoding="utf-8"))]


def test_only_other_tools_code_is_skipped() -> None:
    """Every skipped block is another tool's code (docs/migrating.md's SF and PennyLane sides);
    the migration page ports both, its hybridcv side runs (the template and optax training)."""
    for path in FILES:
        for reason in skip_reasons(path):
            assert path.name == "migrating.md" and (
                "Strawberry Fields code" in reason or "PennyLane CV code" in reason), (
                f"{path.name}: a skipped example ({reason!r}); examples must run")
    page = ROOT / "docs" / "migrating.md"
    blocks = python_blocks(page)
    skipped = [b.code for b in blocks if b.skip]
    run = "".join(b.code for b in blocks if not b.skip)
    assert any("import strawberryfields" in c for c in skipped)
    assert any("qml.CVNeuralNetLayers" in c for c in skipped)
    assert "cv_neural_net_layers(prog" in run and "optax.adam" in run and "load_blackbird" in run


def test_block_extraction(tmp_path) -> None:
    page = tmp_path / "page.md"
    page.write_text("text\n```python\nx = 1\n```\n```bash\nls\n```\n"
                    "<!-- docs-test: skip takes an hour -->\n```python\ny = 2\n```\n")
    assert python_blocks(page) == [Block(2, "x = 1\n", False), Block(9, "y = 2\n", True)]
    page.write_text("```py\nx = 1\n```\n")
    with pytest.raises(AssertionError, match="fence ```py"):
        python_blocks(page)


@pytest.mark.parametrize("path", [p for p in FILES if python_blocks(p)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_examples_run(path: Path, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HYBRIDCV_CACHE_DIR", str(tmp_path / "cache"))
    namespace: dict = {"__name__": "__docs__"}
    for block in python_blocks(path):
        if block.skip:
            continue
        where = f"{path.relative_to(ROOT)}:{block.line}"
        try:
            exec(compile(block.code, where, "exec"), namespace)  # noqa: S102 - our own docs
        except Exception as exc:
            raise AssertionError(f"the example at {where} failed: {exc!r}") from exc
