"""Synthetic gait generator: data contract, grounding on normative curves, variability,
determinism, foot-acc heel strikes, retraction control, tidy round trip."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.signal import find_peaks

from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.datasets.synthetic.validate import curve_stats, load_bovi, stride_curves
from gaitexp.trials.trial import PAPER_MODES, STEADY_MODES

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="module")
def trials():
    return SyntheticDataset(seed=0).load()


@pytest.fixture(scope="module")
def curves(trials):
    return stride_curves(trials)


@pytest.fixture(scope="module")
def bovi():
    if not (SHARED / "normative").is_dir():
        pytest.skip("../shared/data not available")
    return load_bovi(SHARED)


# ---------------------------------------------------------------- contract
def test_contract(trials):
    cols = {"time_s", "thigh_deg", "knee_deg", "ankle_deg", "foot_acc_up_mps2", "heel_strike", "toe_off",
            "mode", "speed_mps"}
    seen = set()
    for tr in trials:
        assert cols <= set(tr.data.columns)
        assert tr.source == "synthetic" and tr.rate_hz == 100.0 and tr.side == "R"
        assert tr.data["heel_strike"].dtype == bool and tr.data["toe_off"].dtype == bool
        hs = tr.heel_strike_idx
        assert hs[0] > 0, "samples before the first heel strike exist"
        modes = tr.mode
        for a, b in zip(hs[:-1], hs[1:]):
            assert len(set(modes[a:b])) == 1, "mode constant within a stride"
            seen.add(modes[a])
        # one toe-off per stride, between the heel strikes
        to = np.flatnonzero(tr.data["toe_off"].to_numpy())
        assert np.all(np.histogram(to, bins=hs)[0] == 1)
        assert np.all(np.isfinite(tr.data[list(cols - {"mode", "heel_strike", "toe_off"})].to_numpy(float)))
    assert seen == set(PAPER_MODES)


def test_strides_per_mode(curves):
    for m in PAPER_MODES:
        n_per_subject = pd.Series(curves[m]["subject"]).value_counts()
        assert len(n_per_subject) == 4 and n_per_subject.min() >= 16, m


def test_hydra_entry_composes():
    conf_dir = Path(__file__).resolve().parents[1] / "conf"
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from gaitexp.schemas import register_all

    register_all()
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = compose(config_name="dataset/synthetic")
    node = OmegaConf.create(OmegaConf.to_container(cfg.dataset, resolve=False))
    node.seed = 3
    node.n_subjects = 1
    node.strides_per_mode = 2
    node.modes = ["LW"]
    ds = instantiate(node)
    assert isinstance(ds, SyntheticDataset) and ds.modes == ["LW"] and ds.seed == 3
    assert len(ds.load()) == 1


# ---------------------------------------------------------------- grounding
#: (mode, channel, phase range compared) -- SA/SD ends are Bovi's level-landing swings
WINDOWS = [
    ("LW", "thigh_deg", (0.0, 1.0)), ("LW", "knee_deg", (0.0, 1.0)),
    ("SA", "thigh_deg", (0.0, 0.65)), ("SA", "knee_deg", (0.0, 0.70)),
    ("SD", "thigh_deg", (0.0, 1.0)), ("SD", "knee_deg", (0.0, 0.85)),
]


@pytest.mark.real_data
@pytest.mark.parametrize("mode,ch,win", WINDOWS)
def test_mean_inside_normative_band(curves, bovi, mode, ch, win):
    g = np.linspace(0, 1, 101)
    sel = (g >= win[0]) & (g <= win[1])
    mu = curves[mode]["curves"][ch].mean(0)
    bm, bs = bovi[mode][ch]
    inside = np.abs(mu - bm) <= 2 * bs
    assert inside[sel].mean() >= 0.9, f"{mode} {ch}: inside {inside[sel].mean():.2f}"


@pytest.mark.real_data
@pytest.mark.parametrize("mode,win", [("LW", (0, 1.0)), ("SA", (0, 1.0)), ("SD", (0, 0.82))])
def test_ankle_shape(curves, bovi, mode, win):
    g = np.linspace(0, 1, 101)
    sel = (g >= win[0]) & (g <= win[1])
    mu = curves[mode]["curves"]["ankle_deg"].mean(0)[sel]
    bm, bs = (x[sel] for x in bovi[mode]["ankle_deg"])
    assert np.corrcoef(mu, bm)[0, 1] > 0.95
    off = np.mean(mu - bm)  # Bovi's ankle offset: compare shapes
    assert np.mean(np.abs(mu - off - bm) <= 2 * bs) >= 0.9


@pytest.mark.real_data
@pytest.mark.parametrize("mode,ch,kind,win", [
    ("LW", "thigh_deg", "max", (0.6, 1.0)), ("LW", "thigh_deg", "min", (0.0, 1.0)),
    ("LW", "knee_deg", "max", (0.0, 1.0)), ("LW", "ankle_deg", "min", (0.0, 1.0)),
    ("SA", "thigh_deg", "min", (0.0, 0.68)), ("SA", "knee_deg", "min", (0.0, 0.62)),
    ("SD", "thigh_deg", "max", (0.0, 1.0)), ("SD", "thigh_deg", "min", (0.0, 1.0)),
    ("SD", "knee_deg", "max", (0.0, 1.0)),
])
def test_extrema_timing(curves, bovi, mode, ch, kind, win):
    g = np.linspace(0, 1, 101)
    sel = (g >= win[0]) & (g <= win[1])
    f = np.argmax if kind == "max" else np.argmin
    mu = curves[mode]["curves"][ch].mean(0)
    bm = bovi[mode][ch][0]
    t_gen, t_ref = g[sel][f(mu[sel])], g[sel][f(bm[sel])]
    assert abs(t_gen - t_ref) <= 0.04, f"{mode} {ch} {kind}: {t_gen:.2f} vs {t_ref:.2f}"


@pytest.mark.real_data
def test_rom_close_to_normative(curves, bovi):
    for mode, ch in [("LW", "thigh_deg"), ("LW", "knee_deg"), ("SD", "thigh_deg"), ("SD", "knee_deg")]:
        rom = curve_stats(curves[mode]["curves"][ch])["rom"]
        ref = curve_stats(bovi[mode][ch][0])["rom"]
        assert abs(rom - ref) <= 0.15 * ref, (mode, ch, rom, ref)


def test_ramps_against_real_statistics(curves):
    # shared/data README section 4 (hip-exo): RA thigh max/min 43.8/-21.9, RD 24.8/-4.8 deg
    ra = curve_stats(curves["RA"]["curves"]["thigh_deg"])
    rd = curve_stats(curves["RD"]["curves"]["thigh_deg"])
    lw = curve_stats(curves["LW"]["curves"]["thigh_deg"])
    assert ra["max"] > lw["max"] + 8 and abs(ra["min"] - lw["min"]) < 6
    assert rd["min"] > lw["min"] + 8 and rd["rom"] < lw["rom"] - 10
    late = slice(50, None)  # swing maxima (RA's may sit at heel strike, hip-exo: 0.90-0.96)
    g = np.linspace(0, 1, 101)[late]
    assert g[np.argmax(curves["RA"]["curves"]["thigh_deg"].mean(0)[late])] >= 0.85
    assert 0.75 <= g[np.argmax(curves["RD"]["curves"]["thigh_deg"].mean(0)[late])] <= 0.9


# ---------------------------------------------------------------- variability
def test_stride_time_cv_steady(trials):
    for tr in trials:
        if tr.trial not in STEADY_MODES:
            continue
        d = np.diff(tr.time_s[tr.heel_strike_idx])
        cv = d.std() / d.mean()
        assert 0.01 <= cv <= 0.05, f"{tr.key}: stride-time CV {cv:.3f}"


def test_between_subject_and_shape_variation(curves):
    c = curves["LW"]["curves"]["thigh_deg"]
    subj = curves["LW"]["subject"]
    means = np.array([c[subj == s].mean(0) for s in np.unique(subj)])
    assert means.std(0).mean() > 1.0  # personal patterns differ
    # not a rescaled template: after per-stride affine normalisation residuals remain
    resid = []
    for s in np.unique(subj):
        cs = c[subj == s]
        ref = cs.mean(0)
        for y in cs:
            A = np.stack([ref, np.ones_like(ref)], 1)
            coef, *_ = np.linalg.lstsq(A, y, rcond=None)
            resid.append(np.sqrt(np.mean((A @ coef - y) ** 2)))
    assert np.median(resid) > 0.8
    # peak timing varies stride to stride
    late = c[:, 60:]
    assert np.std(np.argmax(late, axis=1)) >= 1.0


def test_lw_speed_presets():
    trs = SyntheticDataset(modes=["LW_slow", "LW_fast"], n_subjects=2, strides_per_mode=6).load()
    T = {}
    for tr in trs:
        assert set(tr.mode) == {tr.trial}
        T.setdefault(tr.trial, []).append(np.median(np.diff(tr.time_s[tr.heel_strike_idx])))
        assert abs(tr.data["speed_mps"].median() - (0.8 if tr.trial == "LW_slow" else 1.2)) < 0.1
    assert np.mean(T["LW_slow"]) > np.mean(T["LW_fast"]) * 1.1


# ---------------------------------------------------------------- determinism
def _small(**kw):
    return SyntheticDataset(n_subjects=2, strides_per_mode=3, modes=["LW", "SA", "LW-SD"], **kw).load()


def test_deterministic_by_seed():
    a, b, c = _small(seed=7), _small(seed=7), _small(seed=8)
    for x, y in zip(a, b):
        pd.testing.assert_frame_equal(x.data, y.data, check_exact=True)
    assert not np.allclose(a[0].thigh_deg[:100], c[0].thigh_deg[:100])


def test_subset_does_not_change_other_trials():
    full = {t.key: t for t in _small(seed=1)}
    only = SyntheticDataset(n_subjects=2, strides_per_mode=3, modes=["SA"], seed=1).load()
    for t in only:
        pd.testing.assert_frame_equal(t.data, full[t.key].data, check_exact=True)


# ---------------------------------------------------------------- sensors
def test_foot_acc_heel_strikes(trials):
    for tr in trials:  # every mode, incl. stair contacts
        acc = tr.column("foot_acc_up_mps2")
        pk, _ = find_peaks(acc, height=9.81 + 12.0, distance=int(0.5 * tr.rate_hz))
        hs = tr.heel_strike_idx
        assert len(pk) == len(hs), tr.key
        assert np.max(np.abs(pk - hs)) <= 2, tr.key


def test_sensor_artefacts_and_rates():
    clean = SyntheticDataset(n_subjects=1, strides_per_mode=4, modes=["LW"], noise_deg=0.0).load()[0]
    dirty = SyntheticDataset(n_subjects=1, strides_per_mode=4, modes=["LW"], noise_deg=0.0, spike_rate_hz=0.5,
                             quantization_deg=0.25, dropout_rate_hz=0.5, bias_drift_deg_per_sqrt_s=0.5).load()[0]
    d = dirty.thigh_deg - clean.thigh_deg
    assert np.abs(d).max() > 3  # spikes / drift
    q = dirty.thigh_deg / 0.25
    assert np.allclose(q, np.round(q))
    assert (np.diff(dirty.thigh_deg) == 0).any()  # held samples during dropouts
    for rate in (25.0, 200.0):
        tr = SyntheticDataset(n_subjects=1, strides_per_mode=4, modes=["LW"], rate_hz=rate).load()[0]
        assert abs(np.median(np.diff(tr.time_s)) - 1 / rate) < 1e-9
        assert len(tr.heel_strike_idx) == 5


def test_noise_level():
    a = SyntheticDataset(n_subjects=1, strides_per_mode=4, modes=["LW"], noise_deg=0.0).load()[0]
    b = SyntheticDataset(n_subjects=1, strides_per_mode=4, modes=["LW"]).load()[0]
    assert 0.3 <= np.std(b.thigh_deg - a.thigh_deg) <= 0.5


# ---------------------------------------------------------------- retraction
def _retraction(trs, mode):
    c = stride_curves(trs)[mode]["curves"]["thigh_deg"]
    return np.median(c[:, 55:].max(1) - c[:, -1])


def test_retraction_depth():
    kw = dict(n_subjects=2, strides_per_mode=8, modes=["LW", "SD"], noise_deg=0.0)
    off = SyntheticDataset(retraction_depth=0.0, **kw).load()
    on = SyntheticDataset(retraction_depth=1.0, **kw).load()
    deep = SyntheticDataset(retraction_depth=2.0, **kw).load()
    assert _retraction(off, "LW") < 0.5
    assert 3.0 < _retraction(on, "LW") < 10.0
    assert _retraction(deep, "LW") > 1.5 * _retraction(on, "LW")


# ---------------------------------------------------------------- tidy round trip
def test_cli_synth_roundtrip(tmp_path):
    from gaitexp.datasets.cli import main
    from gaitexp.datasets.tidy import TidyDataset

    assert main(["synth", "--out", str(tmp_path), "--seed", "5", "--subjects", "2", "--strides", "2",
                 "--rate-hz", "50", "--modes", "LW", "SA-LW"]) == 0
    files = sorted(p.name for p in tmp_path.glob("*.parquet"))
    assert "SYN01_LW_R.parquet" in files and "SYN02_CW_1_R.parquet" in files
    back = {(t.subject, t.meta["trial"]): t for t in TidyDataset(str(tmp_path), spike_deg=None, flatline_samples=None).load()}
    ref = SyntheticDataset(seed=5, n_subjects=2, strides_per_mode=2, rate_hz=50, modes=["LW", "SA-LW"]).load()
    for t in ref:
        u = back[(t.subject, t.trial)]
        assert u.source == "synthetic" and u.side == "R" and u.rate_hz == 50
        assert isinstance(u.data["mode"].dtype, pd.CategoricalDtype)  # tidy loads labels as a categorical of str
        pd.testing.assert_frame_equal(u.data.assign(mode=u.data["mode"].astype(str)), t.data, check_exact=True)


def test_continuous_across_heel_strikes():
    trs = SyntheticDataset(n_subjects=2, strides_per_mode=4, noise_deg=0.0, acc_noise_mps2=0.0).load()
    for tr in trs:
        for ch, vmax in (("thigh_deg", 450.0), ("knee_deg", 900.0), ("ankle_deg", 700.0)):
            v = np.abs(np.diff(tr.column(ch))) * tr.rate_hz
            assert v.max() < vmax, (tr.key, ch, v.max())  # deg/s: no jumps between strides
            hs = tr.heel_strike_idx
            assert v[hs - 1].max() < 0.8 * vmax, (tr.key, ch)


def test_validate_cli(tmp_path):
    from gaitexp.datasets.cli import main

    ref = tmp_path / "noref"  # no reference: generated curves only
    assert main(["validate", "--out", str(tmp_path / "rep"), "--reference", str(ref), "--subjects", "1",
                 "--strides", "3", "--modes", "SD"]) == 0
    md = (tmp_path / "rep" / "validation.md").read_text()
    assert "| SD | thigh_deg | synthetic |" in md and "Stride time" in md
    assert (tmp_path / "rep" / "SD.png").stat().st_size > 1000


def test_personal_pattern_stable_across_trials(trials):
    steady = stride_curves([t for t in trials if t.trial == "LW"])["LW"]
    circuit = stride_curves([t for t in trials if t.trial.startswith(("CW", "CCW"))])["LW"]
    subs = np.unique(steady["subject"])

    def mean_of(d, s):
        return d["curves"]["thigh_deg"][d["subject"] == s].mean(0)

    a = np.array([mean_of(steady, s) for s in subs])
    b = np.array([mean_of(circuit, s) for s in subs])
    dist = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).mean(-1))  # rms between subject means
    same, other = np.diag(dist), dist[~np.eye(len(subs), dtype=bool)]
    assert same.max() < np.median(other)
