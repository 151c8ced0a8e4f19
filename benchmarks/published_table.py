"""A benchmark's ``--publish`` file: ``DIR/<folder>/<table>.md``, its first line the note that
names the command that wrote it (``tests/test_published_tables.py`` checks it)."""
from __future__ import annotations

import sys
from pathlib import Path


def publish_table(dest: Path, folder: str, table: str, lines: list[str], script: str, argv: str | None = None) -> Path:
    """Write ``lines`` under ``<!-- written by `python benchmarks/SCRIPT ARGV` -->`` (``argv``:
    the measuring command's arguments, e.g. kept in a saved run; default this command's);
    returns the file."""
    argv = " ".join(sys.argv[1:]) if argv is None else argv
    note = f"<!-- written by `python benchmarks/{script} {argv}` -->"
    out = Path(dest) / folder / f"{table}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join([note, "", *lines]) + "\n")
    return out
