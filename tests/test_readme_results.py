"""The README's results table is the one `gaitexp-pipeline run at_a_glance` wrote.

`gaitexp-pipeline run at_a_glance dataset=tidy dataset.root=../shared/data/real --publish
docs/results/tables` writes docs/results/tables/at_a_glance/at_a_glance.md; the README copies
its table. A number typed into the README, or a table left behind after a re-run, fails here.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PUBLISHED = ROOT / "docs" / "results" / "tables" / "at_a_glance" / "at_a_glance.md"


def table_rows(text: str) -> list[list[str]]:
    """The rows of the first Markdown table in ``text`` (separator row dropped)."""
    rows, started = [], False
    for line in text.splitlines():
        if line.startswith("|"):
            started = True
            if not re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", line.strip()):
                rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif started:
            break
    return rows


def readme_section(title: str) -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 3)
    return text[start : end if end > 0 else None]


def test_readme_results_table_is_the_published_pipeline_table():
    readme = table_rows(readme_section("Results at a glance"))
    published = table_rows(PUBLISHED.read_text())
    assert len(published) > 3 and any(re.search(r"\d\.\d\d", c) for r in published for c in r)
    assert readme == published
    assert "gaitexp-pipeline run at_a_glance" in PUBLISHED.read_text()  # provenance line
