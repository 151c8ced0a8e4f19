"""Nested subject-wise CV of the rule that chooses +experiment=best's per-mode fusion scales.

    python benchmarks/nested_cv_fusion_scale_rules.py [--root ../shared/data/real/hipexo] [--table PATH.npz] \\
        [--publish docs/results/tables]

Runs ``gaitexp.tuning.nested_rule_cv`` on the 5 steady modes + 8 transitions of the shared HipExo
subjects with the grid of ``benchmarks/nested_cv_smoother_scales.py`` (per mode: thigh_noise_scale
1, 2, 4, 8, 1000 x time_noise_scale 0.5, 1.5, 4, 1000; gate 1, history_cv_prior_strides 4,
thigh_history_prior_strides 8, the values that nested CV chose in every fold).

* Candidate rules (``gaitexp.tuning.scale_rules``): each mode's own choice; shrunk toward the
  all-mode error with 1000-64000 pseudo-samples (200 Hz: 5-300 strides); one choice for all
  modes; the own choice only with >= 30000 or 60000 samples (a transition mode has about 25000
  over five subjects).
* Strategies: ``select`` (the rule picked by inner LOSO); ``guard`` (per mode, that rule or the
  fused filter on one input, picked by the inner LOSO of the mode); each candidate rule fixed
  beforehand (its outer score is not a tuned result: picking the best of them after the fact
  is optimistic).
* The two inputs of the fusion are scored by plain LOSO (nothing of theirs is tuned).

``--wide`` adds thigh_noise_scale 16 and time_noise_scale 8 to the grid; ``--add NAME=V1,V2``
another axis, one value for all modes (e.g. ``sigma_thigh_max=1,2``: the ceiling of the thigh
sigma, which a thigh scale of 1000 reaches). ``--table PATH.npz`` keeps the per-point error
table (the slow part) for a re-run; ``--out DIR`` writes the report and JSON there. With
``--publish DIR`` the report goes to ``DIR/nested_cv_fusion_scale_rules/nested_rule_cv.md``
(``_wide`` / ``_<axis>`` suffixes for the variants) and the full result beside it as JSON.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

MODES = "[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"
GRID = {"thigh_noise_scale": [1, 2, 4, 8, 1000], "time_noise_scale": [0.5, 1.5, 4, 1000], "gate": [1],
        "history_cv_prior_strides": [4], "thigh_history_prior_strides": [8]}
WIDE = {"thigh_noise_scale": [1, 2, 4, 8, 16, 1000], "time_noise_scale": [0.5, 1.5, 4, 8, 1000]}
RULES = ["per_mode", "shrink:1000", "shrink:4000", "shrink:16000", "shrink:64000", "pooled",
         "min_samples:30000", "min_samples:60000"]
INPUTS = {"piecewise_sigmoid_kalman_adaptive": ["estimator=piecewise_sigmoid", "smoother=kalman_adaptive"],
          "time_based_kalman_adaptive": ["estimator=time_based", "smoother=kalman_adaptive"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="../shared/data/real/hipexo")
    ap.add_argument("--wide", action="store_true", help="add thigh_noise_scale 16 and time_noise_scale 8")
    ap.add_argument("--add", action="append", default=[], metavar="NAME=V1,V2",
                    help="another grid axis (a kalman_fused setting with_scales applies, e.g. sigma_thigh_max=1,2)")
    ap.add_argument("--table", type=Path, default=None, help="error table .npz: read if present, else measured and written")
    ap.add_argument("--publish", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=None, help="also write nested_rule_cv.md and .json here (not published)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    from gaitexp.tuning.nested_rule_cv import nested_rule_cv, to_markdown

    data = ["dataset=tidy", f"dataset.root={args.root}", f"dataset.modes={MODES}"]
    from gaitexp.tuning.nested_cv import parse_grid

    grid = {k: [float(v) for v in vals] for k, vals in {**GRID, **(WIDE if args.wide else {}), **parse_grid(args.add)}.items()}
    strategies = ["select", "guard", *[f"rule:{r}" for r in RULES]]
    result = nested_rule_cv([*data, "+experiment=best"], grid, RULES, strategies,
                            {k: [*data, *v] for k, v in INPUTS.items()}, args.table)
    md = to_markdown(result)
    print(md)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "nested_rule_cv.md").write_text(md + "\n")
        (args.out / "nested_rule_cv.json").write_text(json.dumps(result, indent=2) + "\n")
    if args.publish:
        name = "nested_rule_cv" + ("_wide" if args.wide else "") + "".join(f"_{a.partition('=')[0]}" for a in args.add)
        out = publish_table(args.publish, "nested_cv_fusion_scale_rules", name, md.splitlines(), Path(__file__).name)
        out.with_suffix(".json").write_text(json.dumps(result, indent=2) + "\n")
        print("published", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
