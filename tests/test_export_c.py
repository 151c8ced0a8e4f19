"""Exported C tracker: compiled with the system cc, it replays trials to the Python numbers.

Double build vs the job's float64 traces (in memory): s_hat and s_tilde within 1e-9, desired
angles within 1e-6 deg; vs traces.parquet (float32 columns) at float32 precision. Edge
streams (mode switches, NaN samples, non-increasing stamps, recording gaps, unknown labels)
against ``PhaseTracker`` directly, controller currents included. Realtime jobs (the plant
streams): the C tracker with its own heel-strike trigger, fed only the signals the device
reads, gives the job's streamed heel strikes sample for sample and its phases within 1e-9.
+experiment=best (walker thigh calibration, kalman_fused with noise from the walker's recent
strides): the same parity, synthetic and on every shared recording.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from .conftest import require_shared_data
from gaitexp.entry.app import conf_dir
from gaitexp.export.c_export import export_c, pick_fold, read_job_config
from gaitexp.export.c_trigger import trigger_spec
from gaitexp.export.c_spec import ExportError
from gaitexp.export.cli import main as export_main
from gaitexp.engine.fold_models import job_fold_models
from gaitexp.export.replay import compile_replay, device_frame, max_abs_diff as max_err, replay, replay_frame, trial_groups
from gaitexp.engine.job import run_job
from gaitexp.tracking.job_folder import write_outputs
from gaitexp.schemas import register_all
from gaitexp.streaming import PhaseTracker

CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on PATH: the exported C tracker cannot be built")
SYNTH = ["dataset.n_subjects=1", "dataset.strides_per_mode=6", "dataset.modes=[LW,SA,RD]"]
PHASE_TOL, ANGLE_TOL = 1e-9, 1e-6
#: the walker thigh calibration + kalman_fused with noise from the walker's recent strides
BEST = ["+experiment=best"]
CALIBRATED = ("calibrated", "calibrated_global", "best", "best_cv_history", "best_thigh_history", "best_thigh_bins",
              "best_fixed_anchor")


def compose_cfg(overrides):
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["tracking=none", "figures.enabled=false", *overrides])
    GlobalHydra.instance().clear()
    return cfg


def job_folder(overrides, path):
    """Run a job in memory and write its folder; returns (result, job dir)."""
    cfg = compose_cfg(overrides)
    result = run_job(cfg)
    write_outputs(result, cfg, path)
    return result, path


def build(job_dir, out, float32=False, fold=None):
    args = ["c", str(job_dir), "--out", str(out)] + (["--fold", fold] if fold else [])
    assert export_main(args) == 0
    return compile_replay(out, float32=float32, cc=CC)


def check_replay_equals_job(exe, result, job_dir, max_trials=None):
    """Replay every trial of the (single-fold) job; compare with the float64 traces and traces.parquet."""
    mem = result.traces
    disk = pd.read_parquet(job_dir / "traces.parquet")
    assert len(disk) == len(mem)
    worst = {}
    groups = list(trial_groups(mem).groups.values())[:max_trials]
    for idx in groups:
        d = mem.loc[idx]
        o = replay(exe, d["time_s"].to_numpy(), d["thigh_deg"].to_numpy(float), d["heel_strike_detected"].to_numpy(),
                   d["mode"].to_numpy())
        assert len(o) == len(d)
        for col, tol in (("s_hat", PHASE_TOL), ("s_tilde", PHASE_TOL), ("knee_desired_deg", ANGLE_TOL), ("ankle_desired_deg", ANGLE_TOL)):
            err = max_err(o[col], d[col])
            worst[col] = max(worst.get(col, 0.0), err)
            assert err <= tol, f"{col}: C vs Python max |diff| {err:.3g} > {tol} ({d['trial'].iloc[0]})"
            ref32 = disk.loc[idx, col].to_numpy()
            if ref32.dtype == np.float32:  # compacted column: compare at float32 precision
                err32 = max_err(o[col].to_numpy().astype(np.float32), ref32)
                assert err32 <= 4 * np.finfo(np.float32).eps * max(1.0, np.nanmax(np.abs(ref32), initial=1.0)), (col, err32)
            else:
                assert max_err(o[col], ref32) <= tol
    return worst


@pytest.fixture(scope="module")
def synth_jobs(tmp_path_factory):
    """Two small synthetic jobs: the paper's default (kalman + virtual_constraint) and the adaptive PD one."""
    base = tmp_path_factory.mktemp("export_jobs")
    return {
        "paper": job_folder(SYNTH, base / "paper"),
        "adaptive_pd": job_folder(SYNTH + ["estimator.retraction=false", "smoother=kalman_adaptive", "controller=virtual_constraint_pd"],
                                  base / "adaptive_pd"),
        "time_based": job_folder(SYNTH + ["estimator=time_based", "smoother=kalman_adaptive", "smoother.noise_model=profile",
                                          "controller=virtual_constraint_pd"], base / "time_based"),
        "piecewise_online": job_folder(SYNTH + ["estimator=piecewise_online", "controller=virtual_constraint_pd"], base / "piecewise_online"),
        # the walker thigh calibration (estimator.walker_calibration_strides 8), per mode and global
        "calibrated": job_folder(SYNTH + ["estimator=piecewise_sigmoid_calibrated", "smoother=kalman_adaptive",
                                          "controller=virtual_constraint_pd"], base / "calibrated"),
        "calibrated_global": job_folder(SYNTH + ["estimator=piecewise_sigmoid_calibrated", "model_by=global",
                                                 "controller=virtual_constraint_pd"],
                                        base / "calibrated_global"),
        "best": job_folder(SYNTH + BEST + ["controller=virtual_constraint_pd"], base / "best"),
        # kalman_fused's walker noise one at a time: stride-time cv from the history / thigh error ratios
        "best_cv_history": job_folder(SYNTH + BEST + ["smoother.thigh_history_prior_strides=0", "controller=virtual_constraint_pd"],
                                      base / "best_cv_history"),
        "best_thigh_history": job_folder(SYNTH + BEST + ["smoother.history_cv_prior_strides=0", "controller=virtual_constraint_pd"],
                                         base / "best_thigh_history"),
        # the mid-stride anchor with a fixed gain (best's: Kalman weighting), the walker's own anchor phase with a 2-stride prior
        "best_fixed_anchor": job_folder(SYNTH + BEST + ["smoother.mid_stride_anchor_kalman=false",
                                                        "smoother.mid_stride_anchor_gain=0.5",
                                                        "smoother.mid_stride_anchor_walker_prior_strides=2",
                                                        "controller=virtual_constraint_pd"], base / "best_fixed_anchor"),
        # ... the walker's thigh error per phase bin (thigh_history_bins)
        "best_thigh_bins": job_folder(SYNTH + BEST + ["smoother.thigh_history_bins=5", "smoother.thigh_history_prior_strides=2",
                                                      "controller=virtual_constraint_pd"], base / "best_thigh_bins"),
    }


# portable models ------------------------------------------------------------------------
def test_fold_models_are_plain_json_with_the_fitted_numbers(synth_jobs):
    result, job_dir = synth_jobs["adaptive_pd"]
    raw = json.loads((job_dir / "models" / "fold_all.json").read_text())  # any JSON reader, no gaitexp class
    assert raw["format"] == "gaitexp-fold-models" and raw["fold"] == "all"
    fitted = result.models["all"]
    for key, model in fitted["estimator"].models_.items():
        assert raw["estimator"]["models"][key]["stance"]["k"] == model.stance.k  # exact doubles
        assert raw["estimator"]["models"][key]["retraction"] is None  # retraction=false
    assert raw["smoother"]["prior_rate_per_s"] == pytest.approx(fitted["smoother"].prior_rate_per_s_, rel=0, abs=0)
    # the documented spline layout evaluates to the controller's virtual constraint
    sp = raw["controller"]["constraints"]["knee_deg"]["LW"]
    x, coef = np.array(sp["x"]), np.array(sp["coef"])
    for s in (0.0, 0.137, 0.5, 0.999):
        i = min(int(np.searchsorted(x, s, side="right")) - 1, len(coef) - 1)
        a, b, c, d = coef[i]
        u = s - x[i]
        mine = ((a * u + b) * u + c) * u + d
        assert mine == pytest.approx(fitted["controller"].desired("knee_deg", [s], ["LW"])[0], abs=1e-12)
    assert set(job_fold_models(job_dir)) == {"all"}


# compile and compare ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def built(synth_jobs, tmp_path_factory):
    """Each synthetic job exported and its double replay compiled once: name -> (exe, source dir)."""
    if CC is None:
        pytest.skip("no C compiler (cc) on PATH: the exported C tracker cannot be built")
    base = tmp_path_factory.mktemp("export_c")
    return {name: (build(job_dir, base / name), base / name) for name, (_, job_dir) in synth_jobs.items()}


@needs_cc
@pytest.mark.parametrize("name", ["paper", "adaptive_pd", "time_based", "piecewise_online", *CALIBRATED])
def test_c_replay_equals_the_job_traces(synth_jobs, built, name):
    result, job_dir = synth_jobs[name]
    exe, src = built[name]
    if name in CALIBRATED:
        assert_calibration_moves_the_thigh(result)
        code = (src / "gaitexp_tracker.c").read_text()
        assert "est_calibrate(e, t_s, x, heel_strike)" in code
        if name.startswith("best"):
            assert_walker_noise_moves_the_phase(result)
            assert ("sm_blended_cv(" in code) == (name != "best_thigh_history")
            assert ("sm_thigh_row(" in code) == (name != "best_cv_history")
            assert "sm_walker_anchor(" in code  # the mid-stride anchor from the walker's own strides
            assert ("sm_mid_var[" in code) == (name != "best_fixed_anchor")  # Kalman weighting
    worst = check_replay_equals_job(exe, result, job_dir)
    assert set(worst) == {"s_hat", "s_tilde", "knee_desired_deg", "ankle_desired_deg"}
    readme = (src / "README.md").read_text()
    assert "sizeof(gaitexp_tracker)" in readme and "| double |" in readme


def assert_calibration_moves_the_thigh(result, fold="all"):
    """The job's estimator maps the thigh through a walker calibration that is not the identity
    on its first trial (so the C replay's parity covers the calibration arithmetic)."""
    est = result.models[fold]["estimator"]
    assert est.walker_calibration_strides > 0 and est.thigh_range_deg_
    tr = result.traces
    if "fold" in tr and (tr["fold"] == str(fold)).any():  # the fold's own (held-out) trials
        tr = tr[tr["fold"] == str(fold)]
    d = tr[tr["trial"] == tr["trial"].iloc[0]]
    x = d["thigh_deg"].to_numpy(float)
    cal = est.calibrated(d["time_s"].to_numpy(), x, np.flatnonzero(d["heel_strike_detected"].to_numpy(bool)), d["mode"].to_numpy())
    assert np.nanmax(np.abs(cal - x)) > 0.1


FSUM_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv) {
    gaitexp_real v[8];
    int head = atoi(argv[1]), count = argc - 2, k;
    for (k = 0; k < count; ++k) v[(head + k) % 8] = (gaitexp_real)strtod(argv[2 + k], NULL);
    printf("%a\n", (double)est_cal_fsum(v, head, count));
    return 0;
}
"""


@needs_cc
def test_c_calibration_sum_is_math_fsum(tmp_path):
    """The ring sum of the exported walker calibration equals math.fsum bit for bit (a plain sum
    would not: cancellation, round-half-even ties), read from the generated code itself."""
    import math

    from gaitexp.export.c_source import _calibration_code

    code = _calibration_code({"n_strides": 8, "prior_strides": 8.0, "max_gap_s": 0.5, "min_samples": 10,
                              "min_gain": 0.5, "max_gain": 2.0})
    fsum_fn = code[:code.index("static void est_cal_clear")]
    src = tmp_path / "fsum.c"
    src.write_text("#include <math.h>\ntypedef double gaitexp_real;\n#define GX_C(x) ((gaitexp_real)(x))\n"
                   "#define GX_FABS fabs\n" + fsum_fn + FSUM_MAIN)
    exe = tmp_path / "fsum"
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Werror", str(src), "-lm", "-o", str(exe)], check=True)
    rng = np.random.default_rng(11)
    cases = [[1e16, 1.0, -1e16], [1.0, 1e100, 1.0, -1e100], [0.1] * 8, [1.0, 2.0 ** -53, 2.0 ** -106],
             [1.0, 2.0 ** -53, -2.0 ** -106], [3.0, -2.0 ** -52, 2.0 ** -105], []]
    cases += [list(rng.normal(0, 10, int(rng.integers(1, 9))) * 10.0 ** rng.integers(-8, 9, 1)) for _ in range(40)]
    cases += [list(rng.choice([-1, 1], 8) * rng.uniform(0.5, 2.0, 8)) for _ in range(20)]
    n_plain_differs = 0
    for k, vals in enumerate(cases):
        head = k % 8
        out = subprocess.run([str(exe), str(head), *[float(v).hex() for v in vals]], capture_output=True, text=True, check=True)
        got = float.fromhex(out.stdout.strip())
        assert got == math.fsum(vals), (vals, got, math.fsum(vals))
        plain = 0.0
        for v in vals:
            plain += v
        n_plain_differs += plain != math.fsum(vals)
    assert n_plain_differs >= 3  # the cases do tell an exact sum from a plain one


def assert_walker_noise_moves_the_phase(result, fold="all"):
    """kalman_fused's noise from the walker's recent strides changes s_tilde on the first trial
    (the same smoother with both off differs), so the replay's parity covers it."""
    import copy

    fitted = result.models[fold]
    sm = fitted["smoother"]
    assert sm.history_cv_prior_strides > 0 or sm.thigh_history_prior_strides > 0
    off = copy.copy(sm)
    off.history_cv_prior_strides = off.thigh_history_prior_strides = 0.0
    d = result.traces[result.traces["trial"] == result.traces["trial"].iloc[0]]
    args = (d["time_s"].to_numpy(), d["s_hat"].to_numpy(float), np.flatnonzero(d["heel_strike_detected"].to_numpy(bool)),
            d["mode"].to_numpy())
    on_s, off_s = sm.smooth(*args).s_tilde, off.smooth(*args).s_tilde
    np.testing.assert_allclose(on_s, d["s_tilde"].to_numpy(float), atol=1e-9, rtol=0)
    assert np.nanmax(np.abs(on_s - off_s)) > 1e-4


def edge_stream(n=900, seed=5):
    """Thigh-like signal with mid-cycle mode switches, NaN runs, repeated/backward stamps, a gap, unknown labels."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    thigh = 25.0 * np.cos(2 * np.pi * t / 1.1) + rng.normal(0, 0.5, n)
    hs = np.zeros(n, dtype=bool)
    hs[::110] = True
    modes = np.array(["LW"] * n, dtype=object)
    modes[200:420] = "SA"  # switch mid-cycle (at 200, heel strike at 220)
    modes[420:470] = "XX"  # a label without a model
    modes[600:] = "RD"
    thigh[300:306] = np.nan
    thigh[333] = np.nan
    hs[305] = True  # heel strike on a NaN sample
    t[400] = t[399]  # repeated stamp
    t[401] = t[398]  # stamp going back
    t[650:] += 0.8  # a gap longer than max_gap_s (recording break in the stride clocks)
    knee = 30.0 + 20.0 * np.sin(2 * np.pi * t / 1.1)
    ankle = 5.0 * np.cos(2 * np.pi * t / 1.1)
    knee[500:503] = np.nan
    return t, thigh, hs, modes, knee, ankle


@needs_cc
@pytest.mark.parametrize("name", ["adaptive_pd", "time_based", "piecewise_online", *CALIBRATED])
def test_edge_streams_behave_as_phase_tracker(synth_jobs, built, name):
    result, _ = synth_jobs[name]
    fitted = result.models["all"]
    exe, _ = built[name]
    t, thigh, hs, modes, knee, ankle = edge_stream()
    tracker = PhaseTracker(fitted["estimator"], fitted["smoother"], fitted["controller"])
    ref = np.empty((len(t), 6))
    for i in range(len(t)):
        ph = tracker.update(float(t[i]), float(thigh[i]), heel_strike=bool(hs[i]), mode=modes[i])
        i_k, i_a = tracker.step(float(t[i]), float(knee[i]), float(ankle[i]))
        ref[i] = (ph.s_hat, ph.s_tilde, *tracker.ctl.desired_deg, i_k, i_a)
    assert tracker.n_ignored == 2
    if name in CALIBRATED:  # strides were accepted after the 0.8 s gap emptied the calibration
        assert len(tracker.est.cal.cal.buf) >= 1 and tracker.est.cal.cal.offset != 0.0
    if name in ("best", "best_thigh_history", "best_thigh_bins"):  # ... and the walker's thigh reliability
        assert len(tracker.sm.rel.buf) >= 1
    o = replay(exe, t, thigh, hs, modes, knee, ankle)
    cols = ["s_hat", "s_tilde", "knee_desired_deg", "ankle_desired_deg", "knee_current_a", "ankle_current_a"]
    for j, col in enumerate(cols):
        assert max_err(o[col], ref[:, j]) <= (PHASE_TOL if j < 2 else ANGLE_TOL), col
    nan_thigh = np.isnan(o["s_hat"].to_numpy()[300:306])
    assert nan_thigh.all() if name != "time_based" else not nan_thigh.any()  # time_based ignores the thigh


@needs_cc
@pytest.mark.parametrize("name", ["adaptive_pd", "calibrated", "best"])
def test_float32_build_stays_close_to_double(synth_jobs, built, name):
    result, _ = synth_jobs[name]
    exe64, src = built[name]
    exe32 = compile_replay(src, float32=True, cc=CC)
    d = result.traces[result.traces["trial"] == result.traces["trial"].iloc[0]]
    args = (d["time_s"].to_numpy(), d["thigh_deg"].to_numpy(float), d["heel_strike_detected"].to_numpy(), d["mode"].to_numpy())
    a, b = replay(exe64, *args), replay(exe32, *args)
    assert max_err(a["s_tilde"], b["s_tilde"]) < 1e-3  # single precision, a phase error far below the estimator's
    assert 0 < max_err(a["s_hat"], b["s_hat"])  # it is a different build


def test_unsupported_estimator_is_refused_in_one_line(tmp_path, capsys):
    _, job_dir = job_folder(SYNTH + ["estimator=atan2_dot"], tmp_path / "job")
    assert export_main(["c", str(job_dir), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("gaitexp-export: estimator 'atan2_dot' cannot be exported to C "
                   "(supported: piecewise_sigmoid, time_based, piecewise_online, phase_hmm)")
    assert not (tmp_path / "c").exists()
    est = json.loads((job_dir / "models" / "fold_all.json").read_text())["estimator"]
    assert est["layout"] == "generic" and est["settings"]["partner"] == "derivative" and "models_" in est["fitted"]


def test_fold_choice_by_name_or_index_and_multi_fold_jobs_need_one():
    docs = {"AB01": {"fold": "AB01"}, "AB02": {"fold": "AB02"}}
    assert pick_fold(docs, "AB02")["fold"] == "AB02" and pick_fold(docs, "0")["fold"] == "AB01"
    with pytest.raises(ExportError, match=r"2 folds \(AB01, AB02\): pick one with --fold"):
        pick_fold(docs, None)
    with pytest.raises(ExportError, match="--fold AB09: no such fold"):
        pick_fold(docs, "AB09")


# real recordings -----------------------------------------------------------------------------
REAL = [
    ("xsens_paper", ["dataset.root=../shared/data/real/xsens"]),
    pytest.param("xsens_adaptive_pd", ["dataset.root=../shared/data/real/xsens", "estimator.retraction=false",
                                       "smoother=kalman_adaptive", "controller=virtual_constraint_pd"], marks=pytest.mark.slow),
    pytest.param("hipexo_time_based", ["dataset.root=../shared/data/real/hipexo", "dataset.max_files=4", "estimator=time_based"],
                 marks=pytest.mark.slow),
    # +experiment=best (walker thigh calibration) on every shared recording of each set
    ("hipexo_best", ["dataset.root=../shared/data/real/hipexo", *BEST]),
    pytest.param("xsens_best", ["dataset.root=../shared/data/real/xsens", *BEST], marks=pytest.mark.slow),
]


@needs_cc
@pytest.mark.real_data
@pytest.mark.parametrize("name,overrides", REAL, ids=["xsens_paper", "xsens_adaptive_pd", "hipexo_time_based", "hipexo_best",
                                                      "xsens_best"])
def test_c_replay_equals_the_job_on_real_recordings(name, overrides, tmp_path):
    data = require_shared_data()
    overrides = [o.replace("../shared/data", str(data)) for o in overrides]
    result, job_dir = job_folder(["dataset=tidy", *overrides], tmp_path / "job")
    exe = build(job_dir, tmp_path / "c")
    if name.endswith("_best"):
        assert_calibration_moves_the_thigh(result)
        assert_walker_noise_moves_the_phase(result)
        n_files = len(list(Path(overrides[0].split("=", 1)[1]).glob("*.parquet")))
        assert result.traces.groupby(["trial", "side"], observed=True).ngroups == n_files  # every recording replayed
    check_replay_equals_job(exe, result, job_dir)


@needs_cc
@pytest.mark.real_data
@pytest.mark.slow
@pytest.mark.parametrize("name,overrides", [
    ("adaptive_pd", ["dataset.root=../shared/data/real", "smoother=kalman_adaptive", "controller=virtual_constraint_pd"]),
    # the walker calibration and walker-stride noise on subjects the models were not fitted on
    ("hipexo_best", ["dataset.root=../shared/data/real/hipexo", *BEST]),
], ids=["adaptive_pd", "hipexo_best"])
def test_c_replay_equals_the_job_on_all_real_recordings_loso(name, overrides, tmp_path):
    """All of ../shared/data/real (HipExo for best), leave-one-subject-out: one export per fold."""
    data = require_shared_data()
    overrides = [o.replace("../shared/data", str(data)) for o in overrides]
    result, job_dir = job_folder(["dataset=tidy", "evaluation=loso", *overrides], tmp_path / "job")
    for k, fold in enumerate(result.models):
        if name == "hipexo_best":
            assert_calibration_moves_the_thigh(result, fold)
        exe = build(job_dir, tmp_path / f"c{k}", fold=str(fold))
        sub = result.traces[result.traces["fold"] == str(fold)]
        one = type(result)(traces=sub.reset_index(drop=True), metrics=result.metrics)
        disk_dir = tmp_path / f"fold{k}"
        disk_dir.mkdir()
        pd.read_parquet(job_dir / "traces.parquet").pipe(lambda df: df[df["fold"] == str(fold)]).reset_index(drop=True).to_parquet(disk_dir / "traces.parquet")
        check_replay_equals_job(exe, one, disk_dir, max_trials=6)


# realtime jobs: the trigger in C ---------------------------------------------------------------
REALTIME = ["+experiment=realtime"]  # smoother=kalman_fused with wrap, reset_lag, reset_anchor=thigh_max
#: a streamed job with another smoother (the realtime experiment's smoother keys are kalman_fused's)
STREAMED = ["controller=virtual_constraint_pd", "controller.control_period_s=0.03", "plant=prosthesis", "plant.phase_source=stream",
            "smoother.wrap=true", "smoother.reset_lag=true", "smoother.reset_anchor=thigh_max"]


def check_streamed_replay(exe, traces: pd.DataFrame, columns, reference: pd.DataFrame | None = None) -> dict:
    """Replay every trial of a streamed job from ``columns`` of ``traces``; against ``reference``
    (default: the same traces): heel strikes equal sample for sample, phases within 1e-9."""
    reference = traces if reference is None else reference
    worst = {"n_heel_strikes": 0}
    for _, idx in trial_groups(traces).groups.items():
        d, ref = traces.loc[idx], reference.loc[idx]
        o = replay_frame(exe, device_frame(d, columns))
        assert len(o) == len(d)
        hs, ref_hs = o["heel_strike"].to_numpy() == 1, ref["heel_strike_rt"].to_numpy(bool)
        assert np.array_equal(hs, ref_hs), (f"{d['trial'].iloc[0]}: heel strikes differ at samples "
                                            f"{np.flatnonzero(hs != ref_hs)[:10].tolist()}")
        worst["n_heel_strikes"] += int(ref_hs.sum())
        for col, tol in (("s_hat", PHASE_TOL), ("s_tilde", PHASE_TOL), ("knee_desired_deg", ANGLE_TOL), ("ankle_desired_deg", ANGLE_TOL)):
            err = max_err(o[col], ref[col])
            worst[col] = max(worst.get(col, 0.0), err)
            assert err <= tol, f"{col}: C vs Python max |diff| {err:.3g} > {tol} ({d['trial'].iloc[0]})"
    return worst


@pytest.fixture(scope="module")
def realtime_jobs(tmp_path_factory):
    """Streamed synthetic jobs, exported and compiled: name -> (result, job dir, exe, replay input columns)."""
    if CC is None:
        pytest.skip("no C compiler (cc) on PATH: the exported C tracker cannot be built")
    base = tmp_path_factory.mktemp("realtime_jobs")
    jobs = {
        "foot_acc": SYNTH + REALTIME,
        "foot_acc_options": SYNTH + REALTIME + ["segmentation.gate=thigh_level", "segmentation.min_jerk_mps3=300",
                                                "segmentation.min_stride_phase=0.6", "segmentation.latency_s=0.02",
                                                "estimator=piecewise_online"],
        "thigh": SYNTH + REALTIME + ["segmentation=thigh", "segmentation.min_stride_phase=0.5"],
        "thigh_argmax_peak": SYNTH + REALTIME + ["segmentation=thigh", "segmentation.peak_offset_s=0",  # no PeakShape
                                                 "segmentation.peak_fall_gain=0", "segmentation.peak_rise_gain=0",
                                                 "segmentation.peak_rise5_gain=0"],
        "thigh_kalman": SYNTH + ["segmentation=thigh", "smoother=kalman", *STREAMED],
        "thigh_adaptive": SYNTH + ["segmentation=thigh", "smoother=kalman_adaptive", *STREAMED],
        "thigh_label_free": SYNTH + REALTIME + ["segmentation=thigh", "estimator=piecewise_online", "model_by=global"],
        "events": SYNTH + REALTIME + ["segmentation=events"],
        # the mid-stride anchor at the thigh minimum, on and off, and with the walker's thigh noise (a table row per segment)
        "thigh_mid_anchor": SYNTH + REALTIME + ["segmentation=thigh", "smoother.mid_stride_anchor=thigh_min",
                                                "smoother.mid_stride_anchor_gain=0.8"],
        "thigh_no_mid_anchor": SYNTH + REALTIME + ["segmentation=thigh", "smoother.mid_stride_anchor=none"],
        # the thigh trigger's stance-bump test (a low threshold so that it acts on the synthetic thigh)
        "thigh_stance_bump": SYNTH + REALTIME + ["segmentation=thigh", "segmentation.stance_bump_swing_deg=60",
                                                 "segmentation.stance_bump_phase=0.8", "segmentation.delay_max_s=0.05"],
        "thigh_mid_anchor_walker": SYNTH + REALTIME + ["segmentation=thigh", "smoother.mid_stride_anchor=thigh_min",
                                                       "smoother.thigh_history_prior_strides=4"],
        # no trigger: the phase filtered from the thigh (estimator=phase_hmm, smoother=none), per mode and label-free
        "hmm": SYNTH + ["+experiment=realtime_hmm"],
        "hmm_label_free": SYNTH + ["+experiment=realtime_hmm", "model_by=global"],
    }
    out = {}
    for name, overrides in jobs.items():
        result, job_dir = job_folder(overrides, base / name)
        info = export_c(job_dir, base / f"{name}_c")
        out[name] = (result, job_dir, compile_replay(base / f"{name}_c", cc=CC), info["inputs"])
    return out


def test_mid_stride_anchor_moves_the_phase_not_the_heel_strikes(realtime_jobs):
    """The anchor jobs above exercise the correction: their phases differ from the job without it."""
    on, off = realtime_jobs["thigh_mid_anchor"][0].traces, realtime_jobs["thigh_no_mid_anchor"][0].traces
    assert np.array_equal(on["heel_strike_rt"].to_numpy(bool), off["heel_strike_rt"].to_numpy(bool))
    assert max_err(on["s_tilde"], off["s_tilde"]) > 1e-3


def test_stance_bump_job_moves_heel_strikes(realtime_jobs):
    """The stance-bump + delay-cap job above exercises the options: its heel strikes are not the default
    trigger's (the stance-bump branch acts on the real recordings, test_..._on_real_recordings)."""
    on, off = realtime_jobs["thigh_stance_bump"][0].traces, realtime_jobs["thigh_no_mid_anchor"][0].traces
    hs_on, hs_off = on["heel_strike_rt"].to_numpy(bool), off["heel_strike_rt"].to_numpy(bool)
    assert hs_on.any() and not np.array_equal(hs_on, hs_off)


@needs_cc
@pytest.mark.parametrize("name,inputs", [
    ("foot_acc", ["time_s", "thigh_deg", "foot_acc_up_mps2", "mode"]),
    ("foot_acc_options", ["time_s", "thigh_deg", "foot_acc_up_mps2", "mode"]),
    ("thigh", ["time_s", "thigh_deg", "mode"]),
    ("thigh_argmax_peak", ["time_s", "thigh_deg", "mode"]),
    ("thigh_kalman", ["time_s", "thigh_deg", "mode"]),
    ("thigh_adaptive", ["time_s", "thigh_deg", "mode"]),
    ("thigh_label_free", ["time_s", "thigh_deg"]),  # neither a foot sensor nor a mode label
    ("events", ["time_s", "thigh_deg", "mode", "heel_strike"]),  # the recorded heel strikes are the input
    ("thigh_mid_anchor", ["time_s", "thigh_deg", "mode"]),
    ("thigh_no_mid_anchor", ["time_s", "thigh_deg", "mode"]),
    ("thigh_stance_bump", ["time_s", "thigh_deg", "mode"]),
    ("thigh_mid_anchor_walker", ["time_s", "thigh_deg", "mode"]),
    # no trigger: the heel strikes are where the phase wraps (plant.heel_strike_from=phase)
    ("hmm", ["time_s", "thigh_deg", "mode"]),
    ("hmm_label_free", ["time_s", "thigh_deg"]),  # the thigh alone: no foot sensor, no label, no heel strikes
])
def test_c_trigger_replay_equals_the_streamed_job(realtime_jobs, name, inputs):
    result, job_dir, exe, export_inputs = realtime_jobs[name]
    assert export_inputs == inputs
    worst = check_streamed_replay(exe, result.traces, inputs)
    # heel strikes were found (the first sample of a trial is the tracker's forced start)
    assert worst["n_heel_strikes"] > 2 * result.traces.groupby(["trial", "side"], observed=True).ngroups
    disk = pd.read_parquet(job_dir / "traces.parquet")  # the device's inputs are kept
    assert set(inputs) - {"heel_strike"} <= set(disk.columns)


@needs_cc
def test_c_phase_hmm_edge_stream_behaves_as_the_twin(realtime_jobs):
    """phase_hmm: NaN runs, repeated and backward stamps, a 0.8 s gap, mode switches, an unknown label:
    C == PhaseTracker (heel strikes where the phase wraps); a heel-strike column is not read."""
    result, _, exe, _ = realtime_jobs["hmm"]
    fitted = result.models["all"]
    t, thigh, _, modes, _, _ = edge_stream()
    tracker = PhaseTracker(fitted["estimator"], fitted["smoother"], None, heel_strikes_from_phase=True)
    ref = [tracker.update(float(t[i]), float(thigh[i]), False, modes[i]) for i in range(len(t))]
    ref_hs = np.array([p.heel_strike for p in ref])
    for hs in (np.zeros(len(t), dtype=int), (np.arange(len(t)) % 37 == 0).astype(int)):
        o = replay_frame(exe, pd.DataFrame({"time_s": t, "thigh_deg": thigh, "mode": modes, "heel_strike": hs}))
        assert np.array_equal(o["heel_strike"].to_numpy() == 1, ref_hs)
        assert max_err(o["s_hat"], [p.s_hat for p in ref]) <= PHASE_TOL
        assert max_err(o["s_tilde"], [p.s_tilde for p in ref]) <= PHASE_TOL
    assert np.isfinite([p.s_hat for p in ref]).sum() > 0.9 * len(t) and ref_hs[1:].sum() >= 3


def test_phase_hmm_table_with_a_non_finite_number_is_refused(tmp_path):
    from gaitexp.export.c_spec import build_spec

    _, job_dir = job_folder(SYNTH + ["+experiment=realtime_hmm"], tmp_path / "job")
    doc = json.loads((job_dir / "models" / "fold_all.json").read_text())
    assert doc["estimator"]["layout"] == "phase_hmm" and len(doc["estimator"]["models"]["*"]["mu_x"]) == 100
    build_spec(doc)  # as written: exportable
    doc["estimator"]["models"]["LW"]["ia"][7] = None  # NaN in the JSON
    with pytest.raises(ExportError, match="estimator phase_hmm: a model table holds a non-finite number"):
        build_spec(doc)


@needs_cc
def test_replay_names_a_missing_input_column(realtime_jobs):
    result, _, exe, _ = realtime_jobs["foot_acc"]
    d = result.traces.iloc[:50]
    proc = subprocess.run([str(exe)], input=device_frame(d, ["time_s", "thigh_deg", "mode"]).to_csv(index=False),
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("gaitexp_replay: input header has no column foot_acc_up_mps2 "
                                   "(the heel-strike trigger reads the foot acceleration)")


def edge_acc(t, seed=9):
    """Foot acceleration: impacts with the thigh flexed and extended, a slow hump, NaN, an impact on an ignored stamp."""
    rng = np.random.default_rng(seed)
    acc = 9.8 + rng.normal(0, 1.0, len(t))
    acc[50::110] = 30.0  # impacts with the thigh flexed (heel strikes) ...
    acc[100::110] = 30.0  # ... and with the thigh extended (toe-off, gated out)
    acc[150:160] = np.linspace(9.8, 25.0, 10)  # a slow hump: no impact slope
    acc[270:275] = np.nan
    acc[401] = 40.0  # on an ignored (backward) stamp
    return acc


@needs_cc
@pytest.mark.parametrize("name", ["foot_acc", "foot_acc_options", "thigh", "thigh_kalman", "thigh_adaptive"])
def test_c_trigger_edge_stream_behaves_as_the_twin(realtime_jobs, name):
    """NaN runs, repeated and backward stamps, a 0.8 s gap, mode switches: C == PhaseTracker with the job's twin."""
    from hydra.utils import instantiate

    result, job_dir, exe, inputs = realtime_jobs[name]
    fitted = result.models["all"]
    t, thigh, _, modes, _, _ = edge_stream()
    acc = edge_acc(t)
    twin = instantiate(read_job_config(job_dir)["segmentation"]).online(100.0)
    tracker = PhaseTracker(fitted["estimator"], fitted["smoother"], None, trigger=twin)
    ref = [tracker.update(float(t[i]), float(thigh[i]), False, modes[i], float(acc[i])) for i in range(len(t))]
    o = replay_frame(exe, pd.DataFrame({"time_s": t, "thigh_deg": thigh, "foot_acc_up_mps2": acc, "mode": modes}))
    assert np.array_equal(o["heel_strike"].to_numpy() == 1, np.array([p.heel_strike for p in ref]))
    assert twin.n_events >= 4
    assert max_err(o["s_hat"], [p.s_hat for p in ref]) <= PHASE_TOL
    assert max_err(o["s_tilde"], [p.s_tilde for p in ref]) <= PHASE_TOL


@pytest.mark.parametrize("overrides,message", [
    (["segmentation.mark=peak"], "segmentation.mark=peak: the peak is known only after the crossing (look-ahead)"),
    (["segmentation=thigh", "segmentation.causal=false"], "segmentation.causal=false places heel strikes before"),
    (["segmentation=thigh", "segmentation.lowpass_hz=8"], "segmentation.lowpass_hz=8"),
])
def test_look_ahead_triggers_are_refused_in_one_line(overrides, message):
    cfg = {"plant": {"_target_": "gaitexp.plant.prosthesis.ProsthesisPlant", "phase_source": "stream"}}
    from omegaconf import OmegaConf

    cfg["segmentation"] = OmegaConf.to_container(compose_cfg(SYNTH + REALTIME + overrides).segmentation)
    with pytest.raises(ExportError, match=re.escape(message)):
        trigger_spec(cfg)


@needs_cc
def test_label_free_piecewise_online_needs_no_mode_column(tmp_path):
    """estimator=piecewise_online model_by=global: the replay reads time_s, thigh_deg and heel_strike only."""
    result, job_dir = job_folder(SYNTH + ["estimator=piecewise_online", "model_by=global"], tmp_path / "job")
    exe = build(job_dir, tmp_path / "c")
    assert "#define GAITEXP_NEEDS_MODE 0" in (tmp_path / "c" / "gaitexp_tracker.h").read_text()
    for _, idx in list(trial_groups(result.traces).groups.items())[:3]:
        d = result.traces.loc[idx]
        o = replay_frame(exe, device_frame(d, ["time_s", "thigh_deg", "heel_strike"]))
        for col in ("s_hat", "s_tilde"):
            assert max_err(o[col], d[col]) <= PHASE_TOL


REAL_STREAMED = [
    ("xsens_foot_acc", ["dataset.root=../shared/data/real/xsens", *REALTIME], ["time_s", "thigh_deg", "foot_acc_up_mps2", "mode"]),
    pytest.param("xsens_foot_acc_label_free", ["dataset.root=../shared/data/real/xsens", *REALTIME, "estimator=piecewise_online",
                                                "model_by=global"], ["time_s", "thigh_deg", "foot_acc_up_mps2"], marks=pytest.mark.slow),
    pytest.param("hipexo_thigh", ["dataset.root=../shared/data/real/hipexo", *REALTIME, "segmentation=thigh"],
                 ["time_s", "thigh_deg", "mode"], marks=pytest.mark.slow),
    pytest.param("hipexo_thigh_label_free", ["dataset.root=../shared/data/real/hipexo", *REALTIME, "segmentation=thigh",
                                             "estimator=piecewise_online", "model_by=global"], ["time_s", "thigh_deg"],
                 marks=pytest.mark.slow),
    # the device's thigh trigger has the stance-bump test and the delay cap (trigger_preset=realtime); here without them
    pytest.param("hipexo_thigh_offline_trigger", ["dataset.root=../shared/data/real/hipexo", *REALTIME, "segmentation=thigh",
                                                  "trigger_preset=offline"],
                 ["time_s", "thigh_deg", "mode"], marks=pytest.mark.slow),
    # no trigger: estimator=phase_hmm, heel strikes where its phase wraps
    ("xsens_hmm", ["dataset.root=../shared/data/real/xsens", "+experiment=realtime_hmm"], ["time_s", "thigh_deg", "mode"]),
    pytest.param("hipexo_hmm", ["dataset.root=../shared/data/real/hipexo", "+experiment=realtime_hmm"],
                 ["time_s", "thigh_deg", "mode"], marks=pytest.mark.slow),
]


@needs_cc
@pytest.mark.real_data
@pytest.mark.parametrize("name,overrides,columns", REAL_STREAMED,
                         ids=["xsens_foot_acc", "xsens_foot_acc_label_free", "hipexo_thigh", "hipexo_thigh_label_free",
                              "hipexo_thigh_offline_trigger", "xsens_hmm", "hipexo_hmm"])
def test_c_trigger_replay_equals_the_streamed_job_on_real_recordings(name, overrides, columns, tmp_path):
    """Every shared recording of the set: heel strikes to the sample, phases within 1e-9; fed from traces.parquet too."""
    data = require_shared_data()
    overrides = [o.replace("../shared/data", str(data)) for o in overrides]
    result, job_dir = job_folder(["dataset=tidy", *overrides], tmp_path / "job")
    assert export_c(job_dir, tmp_path / "c")["inputs"] == columns
    exe = compile_replay(tmp_path / "c", cc=CC)
    n_files = len(list(Path(overrides[0].split("=", 1)[1]).glob("*.parquet")))
    assert result.traces.groupby(["trial", "side"], observed=True).ngroups == n_files  # every recording replayed
    check_streamed_replay(exe, result.traces, columns)
    # the recordings' signals are float32: traces.parquet holds exactly what the device read
    disk = pd.read_parquet(job_dir / "traces.parquet")
    for col in set(columns) - {"mode", "heel_strike"}:  # heel_strike: the recorded events (heel_strike_detected)
        assert np.array_equal(disk[col].to_numpy(float), result.traces[col].to_numpy(float), equal_nan=True), col
    check_streamed_replay(exe, disk, columns, reference=result.traces)


@needs_cc
@pytest.mark.parametrize("name", ["foot_acc", "thigh"])
def test_float32_build_reports_the_double_builds_heel_strikes(realtime_jobs, name):
    """The trigger computes in double in both builds: float32 sensor values give the same heel strikes."""
    result, _, exe64, inputs = realtime_jobs[name]
    exe32 = compile_replay(exe64.parent, float32=True, cc=CC)
    for _, idx in list(trial_groups(result.traces).groups.items())[:4]:
        frame = device_frame(result.traces.loc[idx], inputs)
        for col in ("thigh_deg", "foot_acc_up_mps2"):
            if col in frame:  # sensor values as a float32 device reads them
                frame[col] = frame[col].to_numpy(np.float32).astype(float)
        a, b = replay_frame(exe64, frame), replay_frame(exe32, frame)
        assert a["heel_strike"].sum() > 2 and np.array_equal(a["heel_strike"], b["heel_strike"])
        assert max_err(a["s_tilde"], b["s_tilde"]) < 1e-3
