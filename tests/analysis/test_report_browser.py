"""report.html in a real headless browser (Chromium): the page loads, every figure decodes, the
tables are there, and a screenshot is taken. Skipped when no Chromium is installed (Debian:
``apt-get install chromium``; set ``HYBRIDCV_CHROMIUM`` to use another binary).

Also a script: ``python tests/analysis/test_report_browser.py REPORT.html [SHOT.png]`` checks a
report made elsewhere (for example ``hybridcv report data/studies/paper.jsonl.gz``) and writes
its screenshot.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--virtual-time-budget=5000")


def chromium() -> str | None:
    """The Chromium binary: ``$HYBRIDCV_CHROMIUM`` or the first of :data:`CANDIDATES` on PATH."""
    env = os.environ.get("HYBRIDCV_CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    return next((p for p in map(shutil.which, CANDIDATES) if p), None)


def render(report: Path, shot: Path, browser: str, width: int = 1280,
           height: int = 6000) -> dict:
    """Load ``report`` in headless ``browser``: the DOM after load (tables, images, and the
    page's own count of decoded figures) and a screenshot at ``shot``."""
    url = Path(report).resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        common = [browser, *FLAGS, f"--user-data-dir={profile}"]
        dom = subprocess.run([*common, "--dump-dom", url], capture_output=True, text=True,
                             timeout=120, check=True).stdout
        subprocess.run([*common, f"--window-size={width},{height}", f"--screenshot={shot}",
                        url], capture_output=True, timeout=120, check=True)
    body = re.search(r"<body([^>]*)>", dom)
    attrs = dict(re.findall(r'data-(\w+)="(\d+)"', body.group(1))) if body else {}
    return {"tables": dom.count("<table"), "images": dom.count("<img"),
            "figures": int(attrs.get("figures", -1)), "decoded": int(attrs.get("decoded", -1)),
            "shot": Path(shot)}


def check(report: Path, shot: Path, browser: str, want_figures: int | None = None,
          want_tables: int | None = None) -> dict:
    """:func:`render` and assert: every figure decoded, the counts wanted, a screenshot that is
    a PNG with more than one colour in it."""
    from matplotlib import image

    got = render(report, shot, browser)
    assert got["figures"] == got["images"] > 0, got
    assert got["decoded"] == got["figures"], f"figures not decoded by the browser: {got}"
    if want_figures is not None:
        assert got["figures"] == want_figures, got
    if want_tables is not None:
        assert got["tables"] == want_tables, got
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = image.imread(shot)
    assert pixels.shape[1] == 1280 and pixels.reshape(-1, pixels.shape[-1]).std(0).max() > 0.05
    return got


@pytest.fixture(scope="module")
def browser() -> str:
    b = chromium()
    if b is None:
        pytest.skip("no Chromium on this machine (apt-get install chromium)")
    return b


def test_report_renders_in_chromium(browser, tmp_path):
    from test_report import _study_folder, _write_extras

    from hybridcv.cli.app import main

    folder = _study_folder(tmp_path / "study")
    _write_extras(folder)
    assert main(["report", str(folder), "-o", str(tmp_path / "r")]) == 0
    html = (tmp_path / "r" / "report.html").read_text()
    tables = html.count("<table>")
    got = check(tmp_path / "r" / "report.html", tmp_path / "shot.png", browser,
                want_figures=4 + 2 + 1 + 1, want_tables=tables)
    assert got["tables"] >= 7  # overall, tests, matched x2, sizes x2, compare, noise, ...


if __name__ == "__main__":
    b = chromium()
    if b is None:
        sys.exit("no Chromium found (apt-get install chromium, or set HYBRIDCV_CHROMIUM)")
    rep = Path(sys.argv[1])
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else rep.with_name("report-screenshot.png")
    res = check(rep, out, b)
    print(f"{rep}: {res['tables']} tables, {res['decoded']} of {res['figures']} figures "
          f"decoded; screenshot {out}")
