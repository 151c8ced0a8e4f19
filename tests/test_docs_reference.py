"""The README and docs/ read as reference, not history: no commit hash outside a published
table's provenance note, every decimal number of the README's prose found in a published
table, every published table cited by a page, and the README and the cost page short."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from .test_published_tables import table_blocks

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PUBLISHED = DOCS / "results" / "tables"
README = ROOT / "README.md"

# 7-40 hex characters with at least one digit and one letter: a (short) commit or content hash
_HASH = re.compile(r"(?<![0-9A-Za-z_])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![0-9A-Za-z_])")
# the note `--publish` writes as a published table's first line, also where a page copies it
_PROVENANCE_LINE = re.compile(r"^<!-- written by `[^`]+`.*-->$")


def hashes_outside_provenance(text: str) -> list[tuple[int, str]]:
    """(line, hash) of every hash-like token on a line that is not a provenance note."""
    return [(i, m.group(0)) for i, line in enumerate(text.splitlines(), 1)
            if not _PROVENANCE_LINE.match(line.strip()) for m in _HASH.finditer(line)]  # fmt: skip


def markdown_files() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def test_no_commit_hash_outside_provenance_lines():
    bad = [f"{p.relative_to(ROOT)}:{line}: {h}" for p in markdown_files() for line, h in hashes_outside_provenance(p.read_text())]
    assert not bad, "commit hashes in the docs (history belongs in git; a page says what holds now):\n" + "\n".join(bad[:40])


def test_hash_check_itself():
    assert hashes_outside_provenance("against 84fe39c in the same run") == [(1, "84fe39c")]
    assert hashes_outside_provenance("| after | e8b2796: wall |\n") == [(1, "e8b2796")]
    assert hashes_outside_provenance("parent run 7a19c49319e94428ad166a641330571c") != []
    note = "<!-- written by `gaitexp-pipeline run x dataset=tidy`, gaitexp 0.1.0+636c99888a5d; jobs: 1 ran, 0 reused -->"
    assert hashes_outside_provenance(note) == []
    assert hashes_outside_provenance("text gaitexp 0.1.0+636c99888a5d") == [(1, "636c99888a5d")]
    assert hashes_outside_provenance("12,255,008 samples, 1531876 rows, 2.4e-14, decade, effaced") == []


def _code_free(text: str) -> str:
    """Markdown without fenced blocks, indented command blocks, inline code and HTML comments."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("    "))
    return re.sub(r"`[^`]*`", "", text)


_DECIMAL = re.compile(r"(?<![\w.])\d+\.\d+(?![\w.])")


def numbers_not_published(text: str, published: str) -> list[str]:
    """Decimal numbers of ``text``'s prose that no published table holds (as written)."""
    found = set(_DECIMAL.findall(published))
    return sorted({n for n in _DECIMAL.findall(_code_free(text)) if n not in found})


def test_readme_numbers_come_from_published_tables():
    """A figure in the README is one the framework wrote under docs/results/tables/."""
    published = "\n".join(p.read_text() for p in PUBLISHED.rglob("*.md"))
    missing = numbers_not_published(README.read_text(), published)
    assert not missing, f"README numbers found in no published table (publish them or drop them): {missing}"


def test_number_check_itself():
    published = "| a | 3.21 | 0.94 µs |\n"
    assert numbers_not_published("It took 0.94 µs and 3.21 %.", published) == []
    assert numbers_not_published("It took 0.95 µs.", published) == ["0.95"]
    assert numbers_not_published("run `gaitexp x=0.95`\n\n    cmd 4.44\n", published) == []


def _pages() -> list[str]:
    """Every page's text (README, docs/**.md outside the published tables)."""
    return [p.read_text() for p in markdown_files() if PUBLISHED not in p.parents]


def cited(table: Path, pages: list[str], page_blocks: set, root: Path = PUBLISHED) -> bool:
    """A published Markdown table is cited when a page copies one of its tables, names its path
    under docs/results/tables/, or names both its file and its folder."""
    rel = table.relative_to(root)
    return (any(b in page_blocks for _, b in table_blocks(table.read_text()))
            or any(str(rel) in t or (table.name in t and f"{rel.parent}/" in t) for t in pages))  # fmt: skip


def test_every_published_table_is_cited_by_a_page():
    """Tables no page cites are dropped (a CSV goes with its Markdown table)."""
    pages = _pages()
    page_blocks = {b for t in pages for _, b in table_blocks(t)}
    uncited = [str(p.relative_to(ROOT)) for p in sorted(PUBLISHED.rglob("*.md")) if not cited(p, pages, page_blocks)]
    orphans = [str(p.relative_to(ROOT)) for p in PUBLISHED.rglob("*.csv") if not p.with_suffix(".md").is_file()]
    assert not uncited and not orphans, f"published tables no page cites (drop them or cite them): {uncited + orphans}"


def test_citation_check_itself(tmp_path):
    t = tmp_path / "sweep_scale" / "sweep_scale.md"
    t.parent.mkdir()
    t.write_text("<!-- written by `python benchmarks/x.py` -->\n\n| a | b |\n|---|---|\n| x | 1.5 |\n")
    copy, changed = "| a | b |\n|---|---|\n| x | 1.5 |\n", "| a | b |\n|---|---|\n| x | 1.6 |\n"
    assert cited(t, ["see `docs/results/tables/sweep_scale/sweep_scale.md`"], set(), tmp_path)
    assert cited(t, ["text", copy], {b for _, b in table_blocks(copy)}, tmp_path)
    assert not cited(t, ["the sweep_scale.md page"], set(), tmp_path)
    assert not cited(t, [changed], {b for _, b in table_blocks(changed)}, tmp_path)


@pytest.mark.parametrize("path,limit", [("README.md", 200), ("docs/results/cost_per_sample.md", 200)])
def test_short_enough_to_read(path, limit):
    n = len((ROOT / path).read_text().splitlines())
    assert n <= limit, f"{path}: {n} lines (at most {limit})"
