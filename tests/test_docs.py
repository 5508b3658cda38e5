"""The README and the docs as a reader meets them: every Python block runs as printed, in order,
page by page (one reader's session per page), and every relative link points at a file.

A block whose first line is ``# not run: <reason>`` is skipped; shell blocks are never run.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
LINK = re.compile(r"\]\(([^)#\s]+)(#[^)\s]*)?\)")
NOT_RUN = "# not run:"


def python_blocks(page: Path) -> list[str]:
    return [body for lang, body in FENCE.findall(page.read_text()) if lang == "python"]


def test_the_block_reader_finds_the_readme_quickstart():
    blocks = python_blocks(ROOT / "README.md")
    assert any("env.reset(seed=" in block and "env.step(" in block for block in blocks)


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.relative_to(ROOT).as_posix())
def test_every_python_block_runs_as_printed(page, monkeypatch, tmp_path):
    blocks = python_blocks(page)
    if not blocks:
        pytest.skip("no Python block")
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)  # whatever a block writes lands here, not in the checkout
    namespace: dict = {"__name__": "__docs__"}
    for number, block in enumerate(blocks, 1):
        first = block.lstrip().splitlines()[0] if block.strip() else ""
        if first.startswith(NOT_RUN):
            assert first[len(NOT_RUN) :].strip(), f"block {number} of {page.name}: give the reason"
            continue
        code = compile(block, f"{page.name}, Python block {number}", "exec")
        exec(code, namespace)  # noqa: S102 - the point of the test
    for value in namespace.values():  # close what the page opened
        close = getattr(value, "close", None)
        if callable(close) and hasattr(value, "action_space"):
            close()


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.relative_to(ROOT).as_posix())
def test_every_relative_link_points_at_a_file(page):
    text = FENCE.sub("", page.read_text())
    for target, _anchor in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # an absolute URL
        assert (page.parent / target).exists(), f"{page.name} links to a missing {target}"


def test_every_docs_page_is_in_the_index():
    index = (ROOT / "docs" / "README.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for page in PAGES[1:]:
        if page.name != "README.md":
            assert f"({page.name})" in index, f"docs/README.md does not list {page.name}"
    for page in ("environment.md", "training.md", "results-v3.md", "human-model.md"):
        assert f"docs/{page}" in readme


def test_the_readme_stays_short():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 260
    prose = [line for line in lines if not line.startswith("|")]
    assert max(len(line) for line in prose) <= 100
