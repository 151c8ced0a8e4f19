"""A benchmark's ``--publish`` file: ``DIR/<folder>/<table>.md``, its first line the note that
names the command that wrote it (``tests/test_published_tables.py`` checks it)."""
from __future__ import annotations

import sys
from pathlib import Path


def publish_table(dest: Path, folder: str, lines: list[str], table: str | None = None) -> Path:
    """Write ``lines`` under the provenance note of this process's command line; returns the file."""
    script = Path(sys.argv[0]).name
    note = f"<!-- written by `python benchmarks/{script} {' '.join(sys.argv[1:])}` -->"
    out = Path(dest) / folder / f"{table or folder}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join([note, "", *lines]) + "\n")
    print(f"published {out}")
    return out
