"""The committed results pages (docs/results/) hold exactly what the pipelines write, and the
claim rules behind docs/results/paper_claims.md give the paper's verdicts on its own numbers."""
from __future__ import annotations

import difflib
from pathlib import Path

import pandas as pd
import pytest

from gaitexp.pipelines.claims import (
    FAILS,
    HOLDS,
    PAPER_REDUCTION_PCT,
    UNTESTABLE,
    JobSource,
    PaperSource,
    claims,
    evaluate,
)
from gaitexp.pipelines.results import JobRecord

ROOT = Path(__file__).resolve().parents[1]
CLAIMS_PAGE = ROOT / "docs" / "results" / "paper_claims.md"


@pytest.mark.slow
def test_paper_claims_page_matches_pipeline_output(tmp_path):
    """`gaitexp-pipeline run paper_claims` (synthetic default) writes the table the page shows."""
    from gaitexp.pipelines.runner import run_pipeline
    from gaitexp.pipelines.spec import find_spec

    report = run_pipeline(find_spec("paper_claims"), outputs=tmp_path, workers=1, mlflow=False)
    assert report.count("ran") == len(report.jobs) > 0  # computed now, nothing reused
    fresh = (report.out_dir / "tables" / "paper_claims.md").read_text().strip()
    page = CLAIMS_PAGE.read_text()
    if fresh not in page:
        diff = "\n".join(difflib.unified_diff(page.splitlines(), fresh.splitlines(), "committed page", "pipeline output", lineterm=""))
        pytest.fail(f"{CLAIMS_PAGE.relative_to(ROOT)} does not contain the fresh synthetic claims table:\n{diff[:6000]}")


def test_claim_rules_on_the_papers_numbers():
    """Every claim the paper's own tables can test holds under its rule; the -37.6 % is Table III's."""
    paper = PaperSource()
    out = {c.key: evaluate(c, paper) for c in claims()}
    assert out["retraction_late_swing"].verdict == UNTESTABLE  # the paper has no ablation / phase bins
    assert {k: o.verdict for k, o in out.items() if k != "retraction_late_swing"} == {
        k: HOLDS for k in out if k != "retraction_late_swing"
    }
    assert round(out["reduction_37_6"].value, 1) == PAPER_REDUCTION_PCT
    assert "LW_slow" in out["reduction_37_6"].text
    assert out["beats_int"].text.startswith("lower in 4/6 modes")  # RD and SA are not lower in Table III


def _record(label: str, rows: list[tuple]) -> JobRecord:
    m = pd.DataFrame(rows, columns=["mode", "signal", "metric", "value"]).assign(subject="all")
    return JobRecord(label, m[["mode", "subject", "signal", "metric", "value"]])


def _rmse(values: dict[str, float], signal="s_tilde") -> list[tuple]:
    return [(mode, signal, "RMSE", v) for mode, v in values.items()]


def test_claim_verdicts_follow_the_numbers():
    """The rules read the jobs: a worse piecewise fails, a missing role is untestable with its reason."""
    modes = ["LW", "RA", "RD", "SA", "SD"]
    good = {m: v for m, v in zip(modes, [2.0, 2.0, 9.0, 3.0, 8.0])}
    base = {m: 5.0 for m in modes}
    src = JobSource("in_sample", {"piecewise": _record("p", _rmse(good)), "atan2_int": _record("i", _rmse(base)),
                                  "atan2_dot": _record("d", _rmse({m: 7.0 for m in modes}))},
                    not_run={"realtime": "no closed-loop job"})
    out = {c.key: evaluate(c, src) for c in claims()}
    assert out["beats_int"].verdict == HOLDS and out["beats_int"].value == pytest.approx(3 / 5)
    assert out["rd_sd_hardest"].verdict == HOLDS
    assert out["reduction_37_6"].value == pytest.approx(-60.0) and out["reduction_37_6"].verdict == HOLDS
    assert out["realtime_error"].verdict == UNTESTABLE and out["realtime_error"].reason == "no closed-loop job"
    assert out["kalman_smoother"].verdict == UNTESTABLE  # no table2 job given

    worse = {m: v + 4.0 for m, v in good.items()}  # 6, 6, 13, 7, 12: above atan2_int's 5 in every mode
    src.records["piecewise"] = _record("p", _rmse(worse))
    out = {c.key: evaluate(c, src) for c in claims()}
    assert out["beats_int"].verdict == FAILS and out["beats_int"].value == 0.0
    assert out["reduction_37_6"].verdict == FAILS

    hat = _rmse({m: 3.0 for m in modes}, "s_hat")
    src.records["table2"] = _record("t2", hat + _rmse({"LW": 1.0, "RA": 1.0, "RD": 4.0, "SA": 1.0, "SD": 1.0}))
    k = evaluate(next(c for c in claims() if c.key == "kalman_smoother"), src)
    assert k.verdict == FAILS and "not: RD" in k.text


def test_majority_rules_need_three_modes():
    """Two scored modes are too few for a 'more than half of the modes' verdict."""
    two = {"LW": 2.0, "RA": 2.0}
    src = JobSource("loso", {"piecewise": _record("p", _rmse(two)), "atan2_int": _record("i", _rmse({"LW": 5.0, "RA": 5.0}))})
    out = evaluate(next(c for c in claims() if c.key == "beats_int"), src)
    assert out.verdict == UNTESTABLE and "only 2 modes" in out.reason
