"""The paper's claims as checks: one :class:`Claim` per claim, each a measure and a verdict rule.

A claim reads its numbers from a *source*: :class:`JobSource` (gaitexp's jobs of one
evaluation, by role) or :class:`PaperSource` (the published Tables II/III and the real-time
numbers in ``paper_tables/``). The same measure and rule run on both, so the paper's own
numbers show what the rule gives on the published data. No result number is stored here;
the only constant is the paper's text figure :data:`PAPER_REDUCTION_PCT` (cited).

Roles: ``piecewise`` / ``atan2_int`` / ``atan2_dot`` (Table III jobs, kalman smoother),
``table2`` (piecewise_sigmoid + kalman on the 13 Table II modes, retraction on),
``without_retraction`` (its twin without the retraction stage), ``realtime`` (closed loop).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from .paper import CITATION, TABLE2_MODES, TABLE3_MODES, paper_value
from .results import JobRecord

HOLDS, FAILS, UNTESTABLE = "holds", "does not hold", "not testable here"
#: Introduction and Discussion: "the RMSE of the smoothed gait phase estimated by the proposed
#: method can reach 37.6% lower than the other two methods" (Chen et al. 2022). It is Table III's
#: LW_slow s̃ RMSE, Ours 4.44 vs φ & ∫φ 7.12: (4.44 - 7.12) / 7.12 = -37.6 %.
PAPER_REDUCTION_PCT = -37.6
#: Table III's modes as gaitexp scores them: LW stands in when the data has no speed split.
TABLE3_SCORED = ("LW_slow", "LW_fast", "LW", "RA", "RD", "SA", "SD")
POOLED = ("all", "steady", "transitions")
BASELINES = {"atan2_int": "φ & ∫φ", "atan2_dot": "φ & φ̇"}
PAPER_TABLE3_METHOD = {"piecewise": "piecewise_sigmoid", "atan2_int": "atan2_int", "atan2_dot": "atan2_dot"}


class Missing(Exception):
    """A number a claim needs is not available (the verdict is 'not testable here', with this reason)."""


# sources ---------------------------------------------------------------------------------
class PaperSource:
    """The published numbers: Table III for the estimator roles, Table II for ``table2``."""

    name = "paper"

    def value(self, role: str, mode: str, signal: str, metric: str) -> float | None:
        if role in PAPER_TABLE3_METHOD:
            return paper_value("table3", mode, signal, metric, method=PAPER_TABLE3_METHOD[role])
        if role == "table2":
            return paper_value("table2", mode, signal, metric)
        if role == "realtime":
            return paper_value("realtime", mode, signal, metric)
        return None

    def modes(self, role: str) -> list[str]:
        if role in PAPER_TABLE3_METHOD:
            return list(TABLE3_MODES)
        if role == "table2":
            return list(TABLE2_MODES)
        if role == "realtime":
            return ["LW_slow"]
        raise Missing("the paper reports no such experiment")

    def bins(self, role: str) -> pd.DataFrame:
        raise Missing("the paper reports no per-phase-bin errors and no run without the retraction stage")


class JobSource:
    """gaitexp's jobs of one evaluation: role -> :class:`JobRecord`; ``not_run``: role -> reason."""

    def __init__(self, name: str, records: dict[str, JobRecord], not_run: dict[str, str] | None = None):
        self.name, self.records, self.not_run = name, records, dict(not_run or {})

    def record(self, role: str) -> JobRecord:
        if role not in self.records:
            raise Missing(self.not_run.get(role, f"no {role!r} job in this pipeline run"))
        return self.records[role]

    def value(self, role: str, mode: str, signal: str, metric: str) -> float | None:
        v = self.record(role).value(mode, signal, metric)
        return None if v is None or not math.isfinite(v) else v

    def modes(self, role: str) -> list[str]:
        return [m for m in self.record(role).pooled()["mode"].unique() if m not in POOLED]

    def bins(self, role: str) -> pd.DataFrame:
        rec = self.record(role)
        b = rec.frame("phase_bins")
        if b is None:
            raise Missing(f"job {rec.label!r} has no phase_bins.parquet")
        return b


# helpers ---------------------------------------------------------------------------------
@dataclass
class Outcome:
    text: str  # the numbers behind the verdict, short
    value: float | None  # the quantity the rule tests
    verdict: str
    reason: str = ""


def f2(v: float) -> str:
    return f"{v:.2f}".replace("-", "−")


def pct(v: float) -> str:
    return f"{v:+.1f} %".replace("-", "−")


def common_modes(src, roles, candidates, signal="s_tilde", metric="RMSE") -> list[str]:
    """Modes of ``candidates`` every role scored (a value for ``signal``/``metric``)."""
    have = [set(src.modes(r)) for r in roles]
    out = [m for m in candidates if all(m in h for h in have)]
    out = [m for m in out if all(src.value(r, m, signal, metric) is not None for r in roles)]
    if "LW_slow" in out and "LW" in out:  # a speed split: LW is not one of Table III's rows
        out.remove("LW")
    if not out:
        raise Missing(f"no mode of {', '.join(candidates)} scored by every job")
    return out


#: a "more than half of the modes" rule needs at least this many modes (or mode x joint cells)
MIN_CELLS = 3


def majority(k: int, n: int, what: str = "modes") -> str:
    if n < MIN_CELLS:
        raise Missing(f"only {n} {what} scored (a majority rule needs >= {MIN_CELLS})")
    return HOLDS if 2 * k > n else FAILS


# claims ----------------------------------------------------------------------------------
def beats(baseline: str) -> Callable:
    def measure(src) -> Outcome:
        modes = common_modes(src, ["piecewise", baseline], TABLE3_SCORED)
        ours = np.array([src.value("piecewise", m, "s_tilde", "RMSE") for m in modes])
        base = np.array([src.value(baseline, m, "s_tilde", "RMSE") for m in modes])
        k = int((ours < base).sum())
        not_lower = [m for m, o, b in zip(modes, ours, base) if not o < b]
        text = (f"lower in {k}/{len(modes)} modes; mean s̃ RMSE {f2(ours.mean())} vs {f2(base.mean())}"
                + (f" (not: {', '.join(not_lower)})" if not_lower else ""))
        return Outcome(text, k / len(modes), majority(k, len(modes)))

    return measure


def reduction(src) -> Outcome:
    modes = common_modes(src, ["piecewise", "atan2_int", "atan2_dot"], TABLE3_SCORED)
    rows = []
    for m in modes:
        ours = src.value("piecewise", m, "s_tilde", "RMSE")
        best = min(("atan2_int", "atan2_dot"), key=lambda b: src.value(b, m, "s_tilde", "RMSE"))
        base = src.value(best, m, "s_tilde", "RMSE")
        rows.append((100.0 * (ours / base - 1.0), m, ours, base, best))
    red, m, ours, base, best = min(rows)
    text = f"{pct(red)} ({m}: {f2(ours)} vs {BASELINES[best]} {f2(base)})"
    return Outcome(text, red, HOLDS if round(red, 1) <= PAPER_REDUCTION_PCT else FAILS)


def dot_worst(src) -> Outcome:
    roles = ["piecewise", "atan2_int", "atan2_dot"]
    modes = common_modes(src, roles, TABLE3_SCORED)
    worst = [max(roles, key=lambda r: src.value(r, m, "s_tilde", "RMSE")) for m in modes]
    k = sum(w == "atan2_dot" for w in worst)
    other = [f"{BASELINES.get(r, 'piecewise')} in {worst.count(r)}" for r in roles if r != "atan2_dot" and r in worst]
    return Outcome(f"worst in {k}/{len(modes)} modes" + (f" (worst instead: {', '.join(other)})" if other else ""),
                   k / len(modes), majority(k, len(modes)))


def joints_better(src) -> Outcome:
    roles = ["piecewise", "atan2_int", "atan2_dot"]
    n = k = 0
    worse, cells = [], []
    for joint in ("knee", "ankle"):
        try:
            modes = common_modes(src, roles, TABLE3_SCORED, signal=joint)
        except Missing:
            continue
        for m in modes:
            ours = src.value("piecewise", m, joint, "RMSE")
            n += 1
            cells.append(f"{m} {joint}")
            if all(ours < src.value(b, m, joint, "RMSE") for b in ("atan2_int", "atan2_dot")):
                k += 1
            else:
                worse.append(f"{m} {joint}")
    if n == 0:
        raise Missing("no knee/ankle virtual-constraint error scored by these jobs")
    verdict = majority(k, n, f"mode × joint cell(s) ({', '.join(cells)})")
    return Outcome(f"lowest in {k}/{n} mode × joint cells" + (f" (not: {', '.join(worse)})" if worse else ""),
                   k / n, verdict)


def kalman(src) -> Outcome:
    modes = common_modes(src, ["table2"], TABLE2_MODES, signal="s_hat")
    modes = [m for m in modes if src.value("table2", m, "s_tilde", "RMSE") is not None]
    hat = np.array([src.value("table2", m, "s_hat", "RMSE") for m in modes])
    tilde = np.array([src.value("table2", m, "s_tilde", "RMSE") for m in modes])
    k = int((tilde < hat).sum())
    not_lower = [m for m, h, t in zip(modes, hat, tilde) if not t < h]
    text = (f"s̃ < ŝ in {k}/{len(modes)} modes; mean RMSE ŝ {f2(hat.mean())} → s̃ {f2(tilde.mean())}"
            + (f" (not: {', '.join(not_lower)})" if not_lower else ""))
    return Outcome(text, k / len(modes), HOLDS if k == len(modes) else FAILS)


def late_swing_rmse(bins: pd.DataFrame, signal: str, from_pct: float) -> float:
    """RMSE pooled over modes (``all``) in the true-phase bins from ``from_pct`` to 100 %."""
    b = bins[(bins["mode"] == "all") & (bins["signal"] == signal) & (bins["lo_pct"] >= from_pct - 1e-9)]
    if b.empty or b["n"].sum() == 0:
        raise Missing(f"no {signal} samples at true phase >= {from_pct:g} %")
    return float(np.sqrt((b["n"] * b["RMSE"] ** 2).sum() / b["n"].sum()))


def retraction(from_pct: float) -> Callable:
    def measure(src) -> Outcome:
        with_, without = src.bins("table2"), src.bins("without_retraction")
        a, b = (late_swing_rmse(x, "s_hat", from_pct) for x in (with_, without))
        ta, tb = (late_swing_rmse(x, "s_tilde", from_pct) for x in (with_, without))
        text = f"ŝ {f2(a)} with vs {f2(b)} without (s̃ {f2(ta)} vs {f2(tb)})"
        return Outcome(text, a - b, HOLDS if a < b else FAILS)

    return measure


def rd_sd_hardest(src) -> Outcome:
    modes = common_modes(src, ["piecewise"], TABLE3_SCORED)
    if not {"RD", "SD"} <= set(modes):
        raise Missing(f"the data has no {' and '.join(m for m in ('RD', 'SD') if m not in modes)} strides")
    rmse = {m: src.value("piecewise", m, "s_tilde", "RMSE") for m in modes}
    ranked = sorted(modes, key=lambda m: -rmse[m])
    others = [m for m in ranked if m not in ("RD", "SD")]
    text = ", ".join(f"{m} {f2(rmse[m])}" for m in ranked[:3]) + (" …" if len(ranked) > 3 else "")
    margin = min(rmse["RD"], rmse["SD"]) - (rmse[others[0]] if others else 0.0)
    return Outcome(text, margin, HOLDS if set(ranked[:2]) == {"RD", "SD"} else FAILS)


def realtime(src) -> Outcome:
    modes = src.modes("realtime")
    mode = next((m for m in ("LW_slow", "LW") if m in modes), None)
    if mode is None or src.value("realtime", mode, "s_tilde", "RMSE") is None:
        raise Missing("the closed-loop job scored no LW_slow / LW strides")
    rmse = src.value("realtime", mode, "s_tilde", "RMSE")
    r = src.value("realtime", mode, "s_tilde", "r")
    ref_rmse = paper_value("realtime", "LW_slow", "s_tilde", "RMSE")
    ref_r = paper_value("realtime", "LW_slow", "s_tilde", "r")
    ok = rmse <= ref_rmse and round(r, 2) >= ref_r
    return Outcome(f"{mode}: s̃ RMSE {f2(rmse)} %, r {f2(r)}", rmse, HOLDS if ok else FAILS)


@dataclass(frozen=True)
class Claim:
    key: str
    claim: str  # what the paper says
    where: str  # where it says it
    rule: str  # the measure and the verdict rule
    measure: Callable


def claims(late_swing_from_pct: float = 85.0) -> list[Claim]:
    t3 = "Table III modes (LW_slow, LW_fast, RA, RD, SA, SD; LW when the data has no speed split)"
    return [
        Claim("beats_int", "piecewise (Ours: φ) estimates the phase better than φ & ∫φ", "Sec. III-B, Table III",
              f"s̃ RMSE per mode over the {t3}; holds if piecewise's is lower in more than half of them (≥ 3 modes)", beats("atan2_int")),
        Claim("beats_dot", "piecewise (Ours: φ) estimates the phase better than φ & φ̇", "Sec. III-B, Table III",
              f"as above, against φ & φ̇", beats("atan2_dot")),
        Claim("reduction_37_6", "s̃ RMSE up to 37.6 % lower than the other two methods", "Sec. I, Sec. IV",
              "per Table III mode 100·(RMSE_piecewise / min(RMSE_∫φ, RMSE_φ̇) − 1), the most negative mode "
              "(the paper's: LW_slow, 4.44 vs φ & ∫φ 7.12); holds if it is ≤ −37.6 %", reduction),
        Claim("dot_worst", "φ & φ̇ is the worst of the three", "Sec. III-B",
              "s̃ RMSE per Table III mode; holds if φ & φ̇'s is the largest of the three in more than half of them (≥ 3 modes)", dot_worst),
        Claim("joints_better", "the desired joint angles are more accurate with piecewise", "Sec. III-B, Table III",
              "knee and ankle virtual-constraint RMSE per Table III mode; holds if piecewise's is below both "
              "baselines' in more than half of the mode × joint cells (≥ 3 cells)", joints_better),
        Claim("kalman_smoother", "the Kalman smoother brings s̃ closer to s than ŝ, in every mode", "Sec. III-A, Table II",
              "piecewise_sigmoid + kalman on the 13 Table II modes; holds if s̃ RMSE < ŝ RMSE in every mode scored", kalman),
        Claim("retraction_late_swing", "the retraction stage removes the late-swing saturation of the phase",
              "Sec. I, contribution (2)",
              f"ŝ RMSE pooled over the Table II modes at true phase ≥ {late_swing_from_pct:g} % (phase_bins), "
              "piecewise with vs without the retraction stage; holds if lower with it", retraction(late_swing_from_pct)),
        Claim("rd_sd_hardest", "RD and SD are the hardest modes", "Sec. IV, Table III",
              f"piecewise s̃ RMSE over the {t3}; holds if RD and SD have the two largest", rd_sd_hardest),
        Claim("realtime_error", "real-time s̃ RMSE 7.50 %, r 0.99 (prosthesis, LW_slow)", "Sec. III-C",
              "closed loop (+experiment=realtime: streaming tracker, foot-IMU heel-strike trigger, simulated "
              "prosthesis), s̃ in LW_slow, else LW; holds if RMSE ≤ 7.50 % and r ≥ 0.99 (2 decimals)", realtime),
    ]


def evaluate(claim: Claim, src) -> Outcome:
    """The claim's outcome on ``src``; a missing number gives 'not testable here' with the reason."""
    try:
        return claim.measure(src)
    except Missing as exc:
        return Outcome("-", None, UNTESTABLE, str(exc))


# the table -------------------------------------------------------------------------------
@dataclass
class ClaimsTable:
    """Rows = claims; columns = the paper's numbers, then gaitexp's per evaluation + verdict."""

    title: str
    claims: list[Claim]
    paper: list[Outcome]
    columns: dict[str, list[Outcome]]  # evaluation -> one outcome per claim
    notes: list[str]

    def markdown(self) -> str:
        head = ["#", "claim (paper)", "paper's numbers (rule on them)"]
        for ev in self.columns:
            head += [f"gaitexp {ev}", f"verdict {ev}"]
        head.append("rule")
        lines = [f"### {self.title}", "", "| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
        for i, c in enumerate(self.claims):
            p = self.paper[i]
            cells = [str(i + 1), f"{c.claim} ({c.where})", f"{p.text} ({verdict_text(p)})"]
            for outs in self.columns.values():
                cells += [outs[i].text, verdict_text(outs[i])]
            cells.append(c.rule)
            lines.append("| " + " | ".join(x.replace("|", "/") for x in cells) + " |")
        return "\n".join(lines + [""] + self.notes + ["", f"Paper: {CITATION}", ""])

    def latex(self) -> str:
        from .tables import _tex_escape

        n_ev = len(self.columns)
        spec = "rp{3.2cm}p{2.6cm}" + "p{2.6cm}p{1.6cm}" * n_ev + "p{4cm}"
        out = [r"% generated by gaitexp-pipeline (claims); UTF-8 text: compile with XeLaTeX or LuaLaTeX",
               r"\begin{table*}[!t]", r"\centering\scriptsize", rf"\caption{{{_tex_escape(self.title)}}}",
               rf"\begin{{tabular}}{{{spec}}}", r"\toprule"]
        head = ["\\#", "claim (paper)", "paper's numbers"] + [x for ev in self.columns for x in (f"gaitexp {ev}", "verdict")] + ["rule"]
        out += [" & ".join(_tex_escape(h) if h != "\\#" else h for h in head) + r" \\", r"\midrule"]
        for i, c in enumerate(self.claims):
            cells = [str(i + 1), f"{c.claim} ({c.where})", f"{self.paper[i].text} ({verdict_text(self.paper[i])})"]
            for outs in self.columns.values():
                cells += [outs[i].text, verdict_text(outs[i])]
            cells.append(c.rule)
            out.append(" & ".join([cells[0]] + [_tex_escape(x) for x in cells[1:]]) + r" \\")
        return "\n".join(out + [r"\bottomrule", r"\end{tabular}", r"\end{table*}", ""])

    def long(self) -> pd.DataFrame:
        rows = []
        for i, c in enumerate(self.claims):
            for source, o in [("paper", self.paper[i])] + [(ev, outs[i]) for ev, outs in self.columns.items()]:
                rows.append({"claim": c.key, "source": source, "text": o.text, "value": o.value,
                             "verdict": o.verdict, "reason": o.reason, "where": c.where, "rule": c.rule})
        return pd.DataFrame(rows)

    def write(self, out_dir, name: str) -> list:
        from .tables import write_table_files

        return write_table_files(self, out_dir, name)


def verdict_text(o: Outcome) -> str:
    return f"{o.verdict}: {o.reason}" if o.reason else o.verdict


def claims_table(title: str, sources: dict[str, JobSource], late_swing_from_pct: float = 85.0,
                 notes: list[str] | None = None) -> ClaimsTable:
    """Every claim on the paper's numbers and on each evaluation's jobs."""
    cs = claims(late_swing_from_pct)
    paper = PaperSource()
    return ClaimsTable(title, cs, [evaluate(c, paper) for c in cs],
                       {ev: [evaluate(c, src) for c in cs] for ev, src in sources.items()}, list(notes or []))
