"""`gaitexp-export c JOB_DIR --out DIR [--fold N]`: a job's fitted tracker as dependency-free C."""
from __future__ import annotations

import argparse
import sys

from .c_spec import ExportError


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="gaitexp-export", description="Export a gaitexp job's fitted tracker (docs/export.md).")
    sub = parser.add_subparsers(dest="target", required=True)
    c = sub.add_parser("c", help="C99 tracker + replay program + README (build: cc -std=c99 -O2 DIR/*.c -lm)")
    c.add_argument("job_dir", metavar="JOB_DIR", help="a job folder (config.yaml + models/fold_*.json)")
    c.add_argument("--out", required=True, metavar="DIR", help="output folder for the C sources")
    c.add_argument("--fold", default=None, metavar="N", help="fold name or 0-based index (needed when the job has several)")
    args = parser.parse_args(argv)
    from .c_export import export_c

    try:
        info = export_c(args.job_dir, args.out, args.fold)
    except (ExportError, FileNotFoundError) as exc:
        print(f"gaitexp-export: {exc}", file=sys.stderr)
        return 2
    fp = info["footprint"]
    size = f"state {fp['double']['state_bytes']} B, tables {fp['double']['table_bytes']} B (double)" if fp else "no cc: footprint not measured"
    print(f"gaitexp-export: fold {info['fold']!r}, {len(info['modes'])} modes -> {info['out']} ({size})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
