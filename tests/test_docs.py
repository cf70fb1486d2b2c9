"""Every Python code block of the pages in ``docs/`` runs as written, like the README's."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = sorted(DOCS.glob("*.md"))
#: (page, block number from 1, code) of every ```python block.
BLOCKS = [
    (page.name, number, code)
    for page in PAGES
    for number, code in enumerate(
        re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.DOTALL), start=1
    )
]


def test_every_page_has_python_to_run():
    assert PAGES
    assert {page.name for page in PAGES} == {name for name, _, _ in BLOCKS}


def test_the_readme_links_every_page():
    readme = (DOCS.parent / "README.md").read_text(encoding="utf-8")
    assert all(f"(docs/{page.name})" in readme for page in PAGES)


@pytest.mark.parametrize(
    "page",
    [*PAGES, DOCS.parent / "README.md", DOCS.parent / "agents" / "README.md"],
    ids=lambda page: page.relative_to(DOCS.parent).as_posix(),
)
def test_every_relative_link_resolves(page):
    """Links and pictures to files of the checkout, relative to the page, lead to files."""
    text = page.read_text(encoding="utf-8")
    targets = [t.split("#")[0] for t in re.findall(r"\]\(([^)\s]+)\)", text) if "://" not in t]
    missing = [t for t in targets if t and not (page.parent / t).exists()]
    assert not missing, f"{page.name} links to missing files: {missing}"


@pytest.mark.parametrize(
    ("page", "number", "code"), BLOCKS, ids=[f"{page}:{number}" for page, number, _ in BLOCKS]
)
def test_a_docs_code_block_runs(page, number, code, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # (a block that writes a relative path writes here)
    exec(compile(code, f"docs/{page} block {number}", "exec"), {"__name__": "docs"})
    assert capsys.readouterr().out  # (every block shows its result)
