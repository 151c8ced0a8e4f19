"""Nested subject-wise CV of +experiment=best's fusion weights on the shared HipExo subjects.

    python benchmarks/nested_cv_smoother_scales.py [--root ../shared/data/real/hipexo] [--publish docs/results/tables]

Runs ``gaitexp.tuning.nested_cv`` with the grid ``+experiment=best`` documents (per mode:
thigh_noise_scale 1, 2, 4, 8, 1000 x time_noise_scale 0.5, 1.5, 4, 1000; gate 1; the walker's own
stride-time noise with a 4-stride prior, history_cv_prior_strides 4 (chosen in every fold of an
earlier run with 0 or 4); the walker's own thigh-phase error off or with an 8-stride prior,
thigh_history_prior_strides 0 or 8) on the 5
steady modes + 8 transitions, prints its report and, with ``--publish DIR``, writes it to
``DIR/nested_cv_smoother_scales/nested_cv.md`` (per outer fold: inner score, outer score,
their ratio; the spread of the chosen values; the choice on all subjects, the bundle's) and
the full result as ``nested_cv.json`` beside it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

MODES = "[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"
GRID = {"thigh_noise_scale": [1, 2, 4, 8, 1000], "time_noise_scale": [0.5, 1.5, 4, 1000], "gate": [1],
        "history_cv_prior_strides": [4], "thigh_history_prior_strides": [0, 8]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="../shared/data/real/hipexo")
    ap.add_argument("--publish", type=Path, default=None)
    args = ap.parse_args(argv)
    from gaitexp.tuning.nested_cv import nested_cv, to_markdown

    overrides = ["dataset=tidy", f"dataset.root={args.root}", "+experiment=best", f"dataset.modes={MODES}"]
    result = nested_cv(overrides, {k: [float(v) for v in vals] for k, vals in GRID.items()}, per_mode=True)
    md = to_markdown(result)
    print(md)
    if args.publish:
        out = publish_table(args.publish, "nested_cv_smoother_scales", "nested_cv", md.splitlines(), Path(__file__).name)
        out.with_suffix(".json").write_text(json.dumps(result, indent=2) + "\n")
        print("published", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
