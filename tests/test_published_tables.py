"""Every numeric table on a results page (docs/results/*.md) is a verbatim copy of a table a
pipeline published under docs/results/tables/ (`gaitexp-pipeline run NAME ... --publish
docs/results/tables`, or a benchmark's `python benchmarks/X.py ... --publish docs/results/tables`). No exemptions: a table typed in by hand or left over from a side
script fails here, with the page, its line and the table's first row."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
PUBLISHED = RESULTS / "tables"

_SEPARATOR = re.compile(r"^\|(\s*:?-+:?\s*\|)+$")
_NUMBER = re.compile(r"\d")


def table_blocks(text: str) -> list[tuple[int, tuple[str, ...]]]:
    """(1-based line of the header, the table's lines) for every Markdown table outside code fences."""
    blocks, current, start, fenced = [], [], 0, False
    lines = text.splitlines()
    for i, raw in enumerate(lines + [""]):
        line = raw.strip()
        if line.startswith("```"):
            fenced = not fenced
        is_row = not fenced and line.startswith("|")
        if is_row:
            if not current:
                start = i + 1
            current.append(line)
            continue
        if len(current) >= 2 and _SEPARATOR.match(current[1].replace(" ", "")):
            blocks.append((start, tuple(current)))
        current = []
    return blocks


def has_number(block: tuple[str, ...]) -> bool:
    """A body cell (below the separator row) holds a digit."""
    return any(_NUMBER.search(cell) for row in block[2:] for cell in row.strip("|").split("|"))


def published_blocks(root: Path = PUBLISHED) -> set[tuple[str, ...]]:
    return {b for p in sorted(root.rglob("*.md")) for _, b in table_blocks(p.read_text())}


def unpublished(page_text: str, published: set[tuple[str, ...]]) -> list[tuple[int, str]]:
    """(line, header row) of each numeric table of a page that no published file holds verbatim."""
    return [(line, b[0]) for line, b in table_blocks(page_text) if has_number(b) and b not in published]


PAGES = sorted(RESULTS.glob("*.md"))


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_results_page_tables_are_published_pipeline_tables(page):
    bad = unpublished(page.read_text(), published_blocks())
    assert not bad, (
        f"{page.relative_to(ROOT)}: {len(bad)} numeric table(s) not copied verbatim from docs/results/tables/ "
        "(publish them with `gaitexp-pipeline run NAME ... --publish docs/results/tables` and copy the block):\n"
        + "\n".join(f"  line {line}: {head[:120]}" for line, head in bad)
    )


_PROVENANCE = re.compile(r"<!-- written by `(gaitexp-pipeline run [a-z0-9_]+|python benchmarks/[a-z0-9_]+\.py)[ `]")


def names_its_command(text: str) -> bool:
    """The first line is the note `gaitexp-pipeline run NAME ... --publish` or a benchmark's
    `--publish` writes: `<!-- written by `gaitexp-pipeline run NAME ...` or `python benchmarks/X.py ...`."""
    first = text.split("\n", 1)[0]
    return bool(_PROVENANCE.match(first)) and first.endswith("-->")


def test_published_tables_name_the_command_that_wrote_them():
    """Each published Markdown file starts with the provenance note `--publish` writes."""
    files = sorted(PUBLISHED.rglob("*.md"))
    assert files, "no published tables under docs/results/tables/"
    bare = [p.relative_to(ROOT) for p in files if not names_its_command(p.read_text())]
    assert not bare, f"published tables without the provenance note: {bare}"


def test_provenance_check_accepts_only_the_publish_notes():
    ok = [
        "<!-- written by `gaitexp-pipeline run at_a_glance dataset=tidy`, gaitexp 0.1.0+abc; jobs: 1 ran, 0 reused -->\n| a |",
        "<!-- written by `python benchmarks/segmentation_accuracy.py --subjects AB01`, gaitexp 0.1.0+abc -->\n# t",
        "<!-- written by `python benchmarks/segmentation_accuracy.py`, gaitexp 0.1.0+abc -->\n",
    ]
    bad = [
        "| a | b |\n",  # no note
        "<!-- typed in by hand -->\n",
        "<!-- written by `python scripts/x.py` -->\n",  # not a benchmark
        "<!-- written by `python benchmarks/../x.py` -->\n",
        "<!-- written by `gaitexp run x` -->\n",
        "\n<!-- written by `python benchmarks/x.py` -->\n",  # not the first line
        "<!-- written by `python benchmarks/x.py`\n",  # unclosed
    ]
    assert all(names_its_command(t) for t in ok)
    assert not any(names_its_command(t) for t in bad)


def test_checker_catches_a_changed_or_hand_typed_table():
    """The check itself: one changed digit, a table no pipeline wrote, a table in a code fence."""
    published_md = "**t**\n\n| a | b |\n|---|--:|\n| x | 1.25 |\n| y | 2.50 |\n"
    published = {b for _, b in table_blocks(published_md)}
    copy = "Intro.\n\n| a | b |\n|---|--:|\n| x | 1.25 |\n| y | 2.50 |\n\nText.\n"
    assert unpublished(copy, published) == []
    changed = copy.replace("2.50", "2.51")
    assert unpublished(changed, published) == [(3, "| a | b |")]
    typed = copy + "\n| k | v |\n|---|---|\n| n | 3 |\n"
    assert unpublished(typed, published) == [(10, "| k | v |")]
    words = copy + "\n| file | role |\n|---|---|\n| `x.py` | the runner |\n"
    assert unpublished(words, published) == []  # no number: not a results table
    fenced = copy + "\n```\n| k | v |\n|---|---|\n| n | 3 |\n```\n"
    assert unpublished(fenced, published) == []
    cut = "| a | b |\n|---|--:|\n| x | 1.25 |\n"  # a subset of the rows is not a verbatim copy
    assert unpublished(cut, published) == [(1, "| a | b |")]


def test_columns_out_one_row_per_job_one_column_per_signal_metric_mode(tmp_path):
    """The `columns` out kind: rows = jobs (sorted by the first column), columns = entries."""
    import pandas as pd

    from gaitexp.pipelines.outs import WRITERS
    from gaitexp.pipelines.results import JobRecord

    def rec(label, lw, all_, knee_peak):
        rows = [("LW", "s_tilde", "RMSE", lw), ("all", "s_tilde", "RMSE", all_), ("LW", "knee_current_a", "peak", knee_peak)]
        m = pd.DataFrame(rows, columns=["mode", "signal", "metric", "value"]).assign(subject="all")
        return JobRecord(label, m[["mode", "subject", "signal", "metric", "value"]])

    out = {"kind": "columns", "name": "t", "title": "T", "sort": True, "labels": {"b": "job B"},
           "columns": ["all", "LW", {"signal": "knee_current_a", "metric": "peak", "mode": "LW", "head": "peak A"},
                       {"mode": "SD"}]}
    paths = WRITERS["columns"](out, [rec("a", 3.0, 4.5, 15.0), rec("b", 2.0, -1.25, 9.5)], tmp_path)
    lines = paths[0].read_text().splitlines()
    assert lines[0] == "**T (s̃ (%) RMSE, unless a column says otherwise)**"
    assert lines[2] == "| job | all | LW | peak A | SD |"
    assert lines[4:6] == ["| job B | −1.25 | 2.00 | 9.50 | - |", "| a | 4.50 | 3.00 | 15.00 | - |"]
    assert pd.read_csv(paths[1])["job"].tolist() == ["job B", "a"]
