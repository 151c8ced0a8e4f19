"""`dataset=camargo2021`: the Camargo et al. 2021 dataset as distributed (MATLAB tables).

Camargo J, Ramanathan A, Flanagan W, Young A (2021). A comprehensive, open-source dataset
of lower limb biomechanics in multiple conditions of stairs, ramps, and level-ground
ambulation and transitions. J Biomech 119:110320 (CC BY 4.0, Mendeley Data, ~24 GB).
Point ``dataset.root`` at the folder that holds the unzipped subject folders
(``AB06/``, ``AB07/``, ... and optionally ``SubjectInfo.mat``)::

    gaitexp dataset=camargo2021 dataset.root=/data/camargo2021 dataset.subjects=[AB06,AB07] \\
        dataset.ambulation=[ramp,stair] dataset.trials='[ramp_1_*,stair_*]'

Layout ``<subject>/<date>/<mode>/<sensor>/<trial>.mat``; each ``.mat`` holds one MATLAB
``table`` read with ``matio.load_from_mat`` (package ``mat-io``; scipy cannot read
tables). Folder, sensor and trial names are matched case-insensitively, because the
dataset's parts differ in capitalisation (``levelground_ccw_normal_01_01`` vs
``LevelGround_...``, ``Ramp_1_L_01_01``, ``Treadmill_01_01``); trial names are reported in
lower case. One Trial per (trial file, side), ``side`` in ``sides``.

Signals (``ik`` table, degrees, 200 Hz, OpenSim coordinates; a trial without ``ik/`` is read
from ``ik_offset/`` when that folder has it, noted in ``trial.meta["ik_sensor"]``)

* **Global thigh angle** = ``pelvis_tilt + hip_flexion_<s>``. OpenSim's ground frame has
  x forward, y up, z to the right; ``pelvis_tilt`` is the pelvis rotation about z and
  ``hip_flexion`` the femur rotation about the pelvis' z axis. A positive rotation about
  +z turns +x towards +y: for the pelvis the front goes up (posterior tilt), for the
  femur the knee goes forward (flexion). In the sagittal plane the two rotations add, so
  the femur's orientation in the ground frame is their sum, positive = knee forward (the
  paper's thigh flexion +). Bovi 2011 satisfies the same identity with its pelvis tilt +
  posterior (``thigh = hip + tilt``, < 0.5 deg rms, see shared/data/README.md). (The
  HipExo curation subtracts its tilt because its tilt is + anterior.) An older script's
  ``hip_flexion - pelvis_tilt`` would be wrong with OpenSim's sign.
  ``pelvis_tilt_sign`` flips the tilt if a copy of the data ever uses the opposite sign.
* **Knee** flexion + : OpenSim's ``knee_angle_<s>`` is negative in flexion in the gait
  models the dataset used, so ``knee_sign: auto`` (default) multiplies by -1 when the
  trial's median knee angle is negative (a walking knee is flexed most of the cycle);
  ``knee_sign: -1`` / ``1`` forces it.
* **Ankle** dorsiflexion + : ``ankle_angle_<s>`` as is.
* **Heel strikes** (ground truth): the reset of the ``HeelStrike`` 0-100 % ramp of
  ``gcRight`` / ``gcLeft`` (a drop of more than 50 %, or a ramp starting below 2 % after
  NaN), mapped to the nearest ``ik`` sample; ``ToeOff`` resets give ``toe_off``.
* **Mode labels**: ``conditions`` holds a ``Label`` table (often at another rate), resampled
  onto the ``ik`` time base (``label_resample: previous`` = sample-and-hold, or
  ``nearest``), mapped with :data:`LABEL_MAP` (walk -> LW, rampascent -> RA, ...,
  walk-stairascent -> LW-SA, idle/stand -> stand, stand-walk -> stand-LW, walk-stand ->
  LW-stand; any label containing ``turn`` -> turn, as the authors' scripts test it with
  ``contains(label,'turn')``; other labels -> unknown, or ``label_map`` in config, which
  wins), then made **stride-level**: a stride (heel strike to next heel strike of this
  leg) with any turn sample is ``turn``; one that contains a transition label gets that
  transition's name, one whose labels change between two steady modes A and B gets
  ``A-B``, any other change (e.g. stand <-> walk) ``transition``. Strides whose label is
  not a paper mode (turn, stand-LW, LW-stand, transition, stand, unknown) are not
  scored; their number per label is counted in the trial's repairs as
  ``strides_excluded_<label>`` (summed in the dataset's ``repairs_`` and the job summary).
  Treadmill trials carry a ``speed`` table instead: label ``LW`` and column ``speed_mps``.
* ``foot_acc_up_mps2`` (when the ``imu`` table exists and has ``<imu_segment>_Accel_*``
  for this side; the dataset's IMUs are on one leg, ``imu_side``): the accelerometer (in
  g, times 9.80665) projected on its mean direction over the trial, i.e. on the sensor's
  average "up" (gravity reads +1 g up at rest), or on a fixed axis ``imu_up_axis``
  (e.g. ``-Y``).
* ``SubjectInfo.mat`` (Subject, Age, Gender, Height, Weight) at ``root`` goes into
  ``trial.meta`` when present.

Missing sensors or trials are reported in ``skipped_`` and skipped (a missing ``gcLeft``
drops only the left side). A ``.mat`` whose MATLAB table mat-io cannot convert (older table
versions lack ``versionSavedFrom``; mat-io then returns an unconverted object) is reported
as "table not convertible", naming the file and mat-io's reason. Every trial goes through
:func:`gaitexp.datasets.repair.clean_trial_frame` (see docs/bad_input.md).
"""
from __future__ import annotations

import fnmatch
import logging
import re
import warnings
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from ..schemas import stage
from ..trials.trial import PAPER_MODES, STEADY_MODES, Trial, TrialError
from .base import Dataset
from .repair import G, clean_trial_frame

log = logging.getLogger(__name__)

AMBULATION = ("levelground", "ramp", "stair", "treadmill")
SIDE_GC = {"R": "gcright", "L": "gcleft"}

#: Camargo label (lower case) -> paper label
LABEL_MAP = {
    "walk": "LW",
    "rampascent": "RA",
    "rampdescent": "RD",
    "stairascent": "SA",
    "stairdescent": "SD",
    "idle": "stand",
    "stand": "stand",
    "stand-walk": "stand-LW",  # gait initiation
    "walk-stand": "LW-stand",  # gait termination
}
#: any Camargo label containing this is a turn (the authors' scripts: ``contains(label,'turn')``)
TURN = "turn"
#: MATLAB classes mat-io converts to a DataFrame (an unconverted one comes back as an opaque object)
TABLE_CLASSES = ("table", "timetable")


def map_label(raw: str, extra: dict | None = None) -> str:
    """One Camargo label -> paper label (``walk-stairascent`` -> ``LW-SA``)."""
    lab = str(raw).strip().lower()
    if extra and lab in extra:
        return extra[lab]
    if TURN in lab:
        return TURN
    if lab in LABEL_MAP:
        return LABEL_MAP[lab]
    if "-" in lab:
        parts = [map_label(p, extra) for p in lab.split("-", 1)]
        if all(p in STEADY_MODES for p in parts):
            return f"{parts[0]}-{parts[1]}"
        return "transition"
    return "unknown"


def stride_modes(modes: np.ndarray, hs: np.ndarray) -> np.ndarray:
    """Make labels constant over each stride (see module docstring)."""
    out = np.asarray(modes, dtype=object).copy()
    for a, b in zip(hs[:-1], hs[1:]):
        seg = out[a:b]
        uniq = list(dict.fromkeys(seg.tolist()))
        if len(uniq) == 1:
            continue
        trans = [u for u in uniq if "-" in u]
        if TURN in uniq:
            label = TURN
        elif trans:
            label = trans[0]
        else:
            steady = [u for u in uniq if u in STEADY_MODES]
            if len(uniq) == 2 and len(steady) == 2:
                label = f"{uniq[0]}-{uniq[1]}"
            else:
                label = "transition"
        out[a:b] = label
    return out


def excluded_strides(modes: np.ndarray, hs: np.ndarray) -> dict[str, int]:
    """``strides_excluded_<label>``: strides of stride-level ``modes`` whose label is not a paper mode."""
    out: dict[str, int] = {}
    for a in hs[:-1]:
        label = str(modes[a])
        if label not in PAPER_MODES:
            key = f"strides_excluded_{label}"
            out[key] = out.get(key, 0) + 1
    return out


def ramp_resets(t_gc: np.ndarray, ramp: np.ndarray, drop: float = 50.0) -> np.ndarray:
    """Times where a 0-100 % gait-cycle ramp restarts (heel strikes / toe-offs)."""
    r = np.asarray(ramp, dtype=float)
    prev, cur = r[:-1], r[1:]
    with np.errstate(invalid="ignore"):
        fall = np.isfinite(prev) & np.isfinite(cur) & (cur < prev - drop)
        start = ~np.isfinite(prev) & np.isfinite(cur) & (cur < 2.0)
    return t_gc[1:][fall | start]


def nearest_index(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` nearest to each of ``times`` (inside the recording)."""
    times = np.asarray(times, dtype=float)
    times = times[(times >= t[0] - 0.5 / 200) & (times <= t[-1] + 0.5 / 200)]
    j = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    j = np.where(np.abs(t[j - 1] - times) <= np.abs(t[j] - times), j - 1, j)
    return np.unique(j)


def resample_labels(t: np.ndarray, t_lab: np.ndarray, labels: np.ndarray, how: str = "previous") -> np.ndarray:
    """Labels at another rate onto ``t``: sample-and-hold (``previous``) or ``nearest``."""
    if how == "nearest":
        j = np.clip(np.searchsorted(t_lab, t), 1, len(t_lab) - 1)
        j = np.where(np.abs(t_lab[j - 1] - t) <= np.abs(t_lab[j] - t), j - 1, j)
    elif how == "previous":
        j = np.clip(np.searchsorted(t_lab, t, side="right") - 1, 0, len(t_lab) - 1)
    else:
        raise ValueError(f"dataset.label_resample={how!r}: use previous or nearest")
    return np.asarray(labels, dtype=object)[j]


def load_mat_tables(path: Path) -> dict[str, pd.DataFrame]:
    """All DataFrame variables of a .mat file; an unreadable file raises TrialError."""
    from matio import load_from_mat

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            contents = load_from_mat(str(path))
    except Exception as exc:  # noqa: BLE001 - matio raises many types on corrupt files
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TrialError(f"{path}: unreadable .mat file (truncated or not a MATLAB table?): {msg}") from exc
    variables = {k: v for k, v in contents.items() if not k.startswith("_")}
    tables = {k: v for k, v in variables.items() if isinstance(v, pd.DataFrame)}
    unconverted = [k for k, v in variables.items() if getattr(v, "classname", None) in TABLE_CLASSES]
    if unconverted:
        reasons = [str(w.message).split(" instead: ", 1)[-1] for w in caught if "Failed to convert" in str(w.message)]
        why = "; ".join(dict.fromkeys(reasons)) or "returned unconverted"
        msg = (f"{path}: table not convertible by mat-io (variable {', '.join(unconverted)}: {why}; "
               "older MATLAB table version? re-save the file with a recent MATLAB)")
        if not tables:
            raise TrialError(msg)
        log.warning("%s; using the other tables", msg)
    if not tables:
        raise TrialError(f"{path}: no MATLAB table inside (variables: {', '.join(contents) or 'none'})")
    return tables


def load_table(path: Path, prefer: tuple[str, ...] = ("data",)) -> pd.DataFrame:
    tables = load_mat_tables(path)
    for k in prefer:
        if k in tables:
            return tables[k]
    return next(iter(tables.values()))


def ik_file(files: dict[str, Path]) -> Path | None:
    """The trial's ``ik`` table, or ``ik_offset`` where ``ik/`` has none."""
    return files.get("ik") or files.get("ik_offset")


def _col(df: pd.DataFrame, name: str, where: Path) -> np.ndarray:
    for c in df.columns:
        if str(c).lower() == name.lower():
            return pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
    raise TrialError(f"{where}: column {name}: missing")


def _wanted(name: str, patterns: list[str]) -> bool:
    return any(fnmatch.fnmatch(name.lower(), p.lower()) for p in patterns)



def _constant_labels(n: int, label: str) -> np.ndarray:
    """``n`` references to one label (``np.full(n, label, object)`` would make a new str per sample)."""
    out = np.empty(n, dtype=object)
    out.fill(label)
    return out

@stage("dataset", "camargo2021")
class Camargo2021Dataset(Dataset):
    """Trials of the Camargo 2021 folder tree (see the module docstring)."""

    def __init__(
        self,
        root: str,  # folder holding AB06/, AB07/, ... (and SubjectInfo.mat)
        subjects: list[str] | None = None,  # e.g. [AB06, AB07, AB08]; None = all found
        modes: list[str] | None = None,  # paper labels scored (LW, RA, ..., LW-RA, ...); None = all
        ambulation: tuple[str, ...] = AMBULATION,  # folders read
        trials: tuple[str, ...] = ("*",),  # trial-name globs, case-insensitive
        exclude: tuple[str, ...] = (),  # globs on <trial> or <subject>/<trial>
        sides: tuple[str, ...] = ("R", "L"),
        knee_sign: str = "auto",  # auto | 1 | -1 (OpenSim knee_angle is negative in flexion)
        pelvis_tilt_sign: int = 1,  # thigh = pelvis_tilt_sign * pelvis_tilt + hip_flexion
        label_resample: str = "previous",  # previous (sample-and-hold) | nearest
        label_map: Mapping[str, str] = MappingProxyType({}),  # extra Camargo label -> paper label
        imu_segment: str = "foot",  # foot | shank: source of foot_acc_up_mps2
        imu_side: str = "R",  # leg that carries the IMUs (unsided column names)
        imu_up_axis: str = "auto",  # auto (mean direction) | X | -Y | ...
        max_trials: int | None = None,
        max_nan_run: int = 10,
        spike_window: int = 5,
        spike_deg: float | None = 5.0,
        flatline_samples: int | None = 8,
    ):
        super().__init__(modes=modes, subjects=subjects)
        self.root = root
        self.ambulation = [a.lower() for a in (ambulation or AMBULATION)]
        bad = [a for a in self.ambulation if a not in AMBULATION]
        if bad:
            raise ValueError(f"dataset.ambulation: unknown {bad} (use {list(AMBULATION)})")
        self.trials = list(trials) if trials else ["*"]
        self.exclude = list(exclude) if exclude else []
        self.sides = [s.upper() for s in (sides or ["R", "L"])]
        if any(s not in SIDE_GC for s in self.sides):
            raise ValueError(f"dataset.sides={self.sides}: use R and/or L")
        if str(knee_sign) not in ("auto", "1", "-1"):
            raise ValueError(f"dataset.knee_sign={knee_sign!r}: use auto, 1 or -1")
        self.knee_sign = str(knee_sign)
        self.pelvis_tilt_sign = int(pelvis_tilt_sign)
        self.label_resample = label_resample
        self.label_map = {str(k).lower(): str(v) for k, v in (label_map or {}).items()}
        self.imu_segment = imu_segment
        self.imu_side = imu_side.upper()
        self.imu_up_axis = imu_up_axis
        self.max_trials = max_trials
        self.clean_kw = dict(
            max_nan_run=max_nan_run, spike_window=spike_window, spike_deg=spike_deg, flatline_samples=flatline_samples
        )
        self.subject_info_: pd.DataFrame | None = None

    # discovery ---------------------------------------------------------------------
    def _subject_info(self, root: Path) -> dict[str, dict]:
        path = next((p for p in root.glob("*.mat") if p.stem.lower() == "subjectinfo"), None)
        if path is None:
            return {}
        try:
            df = load_table(path)
        except TrialError as exc:
            log.warning("%s", exc)
            return {}
        self.subject_info_ = df
        key = next((c for c in df.columns if str(c).lower() == "subject"), None)
        if key is None:
            return {}
        out = {}
        for _, row in df.iterrows():
            rec = {}
            for c, v in row.items():
                v = np.ravel(v)[0] if isinstance(v, np.ndarray) and v.size else v
                if isinstance(v, (np.floating, np.integer)):
                    v = v.item()
                if isinstance(v, (str, int, float)) and c != key:
                    rec[str(c).lower()] = v
            out[str(np.ravel(row[key])[0] if isinstance(row[key], np.ndarray) else row[key])] = rec
        return out

    def discover(self) -> list[dict]:
        """One entry per trial: subject, date, ambulation, name, {sensor: path}."""
        root = Path(self.root).expanduser()
        if not root.is_dir():
            raise FileNotFoundError(f"dataset.root={self.root}: not a directory")
        found = []
        for subj_dir in sorted(p for p in root.iterdir() if p.is_dir()):
            subject = subj_dir.name
            if not self._wants_subject(subject):
                continue
            for date_dir in sorted(p for p in subj_dir.iterdir() if p.is_dir()):
                for mode_dir in sorted(p for p in date_dir.iterdir() if p.is_dir()):
                    amb = mode_dir.name.lower()
                    if amb not in AMBULATION or amb not in self.ambulation:
                        continue
                    per_trial: dict[str, dict[str, Path]] = defaultdict(dict)
                    for sensor_dir in sorted(p for p in mode_dir.iterdir() if p.is_dir()):
                        for f in sorted(sensor_dir.glob("*.mat")):
                            per_trial[f.stem.lower()][sensor_dir.name.lower()] = f
                    for name, files in sorted(per_trial.items()):
                        if not _wanted(name, self.trials):
                            continue
                        if _wanted(f"{subject}/{name}", self.exclude) or _wanted(name, self.exclude):
                            log.info("excluded by config: %s/%s", subject, name)
                            continue
                        found.append(dict(subject=subject, date=date_dir.name, ambulation=amb, name=name, files=files))
        if not found:
            raise FileNotFoundError(
                f"dataset.root={self.root}: no <subject>/<date>/<mode>/<sensor>/<trial>.mat files for "
                f"subjects={self.subjects or 'all'}, ambulation={self.ambulation}, trials={self.trials}"
            )
        return found

    # loading -------------------------------------------------------------------------
    def load(self) -> list[Trial]:
        root = Path(self.root).expanduser()
        entries = self.discover()
        info = self._subject_info(root)
        trials: list[Trial] = []
        seen: set[str] = set()
        for e in entries:
            if self.max_trials is not None and len(trials) >= self.max_trials:
                break
            try:
                new = self.read_trial(e, info.get(e["subject"], {}))
            except (TrialError, OSError, ValueError, KeyError) as exc:
                self._skip(str(ik_file(e["files"]) or e["name"]), str(exc))
                continue
            for tr in new:
                if tr.key in seen:  # same trial name on two dates
                    tr.trial = f"{e['date']}/{tr.trial}"
                seen.add(tr.key)
                self._count_repairs(tr)
                trials.append(tr)
        if not trials:
            raise TrialError(f"dataset.root={self.root}: no usable trial (skipped {len(self.skipped_)})")
        log.info("camargo2021: %d trials, %d skipped, repairs %s", len(trials), len(self.skipped_), self.repairs_)
        return trials

    def _labels(self, e: dict, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        files = e["files"]
        where = files.get("conditions")
        if where is None:
            if e["ambulation"] == "treadmill":
                return _constant_labels(len(t), "LW"), None
            raise TrialError(f"{ik_file(files).parent.parent / 'conditions' / (e['name'] + '.mat')}: missing (sensor conditions)")
        tables = load_mat_tables(where)
        speed = None
        lab_df = None
        for k, df in tables.items():
            cols = {str(c).lower(): c for c in df.columns}
            if "speed" in cols and "header" in cols:
                speed = resample_labels(t, _col(df, "Header", where), _col(df, "speed", where), "previous").astype(float)
            elif "label" in cols and "header" in cols:
                lab_df = df
        if lab_df is None:
            if e["ambulation"] == "treadmill" or speed is not None:
                return _constant_labels(len(t), "LW"), speed
            raise TrialError(f"{where}: column Label: missing (no label table in conditions)")
        t_lab = _col(lab_df, "Header", where)
        raw = lab_df[next(c for c in lab_df.columns if str(c).lower() == "label")].astype(str).to_numpy()
        uniq = {u: map_label(u, self.label_map) for u in pd.unique(raw)}
        unknown = [u for u, m in uniq.items() if m == "unknown"]
        if unknown:
            log.info("%s: labels %s mapped to 'unknown' (set dataset.label_map)", where, unknown)
        mapped = np.array([uniq[r] for r in raw], dtype=object)
        return resample_labels(t, t_lab, mapped, self.label_resample), speed

    def _foot_acc(self, e: dict, side: str, t: np.ndarray) -> np.ndarray | None:
        path = e["files"].get("imu")
        if path is None:
            return None
        try:
            imu = load_table(path)
        except TrialError as exc:
            log.warning("%s (foot_acc_up_mps2 not available)", exc)
            return None
        cols = {str(c).lower(): c for c in imu.columns}
        seg = self.imu_segment.lower()
        axes = {}
        for ax in "xyz":
            for cand in (f"{seg}_{side.lower()}_accel_{ax}", f"{seg}{side.lower()}_accel_{ax}") + (
                (f"{seg}_accel_{ax}",) if side == self.imu_side else ()
            ):
                if cand in cols:
                    axes[ax] = pd.to_numeric(imu[cols[cand]], errors="coerce").to_numpy(dtype=float)
                    break
        if len(axes) < 3:
            return None
        a = np.column_stack([axes["x"], axes["y"], axes["z"]])
        t_imu = _col(imu, "Header", path)
        if self.imu_up_axis == "auto":
            m = np.nanmean(a, axis=0)
            up = (a @ (m / np.linalg.norm(m))) * G
        else:
            m = re.fullmatch(r"([+-]?)([xyzXYZ])", self.imu_up_axis.strip())
            if not m:
                raise ValueError(f"dataset.imu_up_axis={self.imu_up_axis!r}: use auto or [+-]X/Y/Z")
            up = (-1.0 if m.group(1) == "-" else 1.0) * axes[m.group(2).lower()] * G
        return np.interp(t, t_imu, up, left=np.nan, right=np.nan)

    def read_trial(self, e: dict, subject_meta: dict | None = None) -> list[Trial]:
        files = e["files"]
        ik_path = ik_file(files)
        if ik_path is None:
            some = next(iter(files.values()))
            raise TrialError(f"{some.parent.parent / 'ik' / (e['name'] + '.mat')}: missing (sensor ik or ik_offset)")
        ik = load_table(ik_path)
        t = _col(ik, "Header", ik_path)
        labels, speed = self._labels(e, t)
        tilt = self.pelvis_tilt_sign * _col(ik, "pelvis_tilt", ik_path)
        out = []
        for side in self.sides:
            s = side.lower()
            gc_path = files.get(SIDE_GC[side])
            if gc_path is None:
                self._skip(
                    str(ik_path.parent.parent / ("gcRight" if side == "R" else "gcLeft") / (ik_path.stem + ".mat")),
                    f"missing (sensor {'gcRight' if side == 'R' else 'gcLeft'}): side {side} of {e['subject']}/{e['name']} skipped",
                )
                continue
            where = f"{ik_path} [{side}]"
            try:
                gc = load_table(gc_path)
                t_gc = _col(gc, "Header", gc_path)
                hs = nearest_index(t, ramp_resets(t_gc, _col(gc, "HeelStrike", gc_path)))
                try:
                    to = nearest_index(t, ramp_resets(t_gc, _col(gc, "ToeOff", gc_path)))
                except TrialError:
                    to = np.empty(0, dtype=int)
                knee_raw = _col(ik, f"knee_angle_{s}", ik_path)
                if self.knee_sign == "auto":
                    ksign = -1.0 if np.nanmedian(knee_raw) < 0 else 1.0
                else:
                    ksign = float(self.knee_sign)
                modes = stride_modes(labels, hs)
                hs_flag = np.zeros(len(t), dtype=bool)
                hs_flag[hs] = True
                to_flag = np.zeros(len(t), dtype=bool)
                to_flag[to] = True
                df = pd.DataFrame(
                    {
                        "time_s": t,
                        "thigh_deg": tilt + _col(ik, f"hip_flexion_{s}", ik_path),
                        "knee_deg": ksign * knee_raw,
                        "ankle_deg": _col(ik, f"ankle_angle_{s}", ik_path),
                        "heel_strike": hs_flag,
                        "toe_off": to_flag,
                        "mode": modes,
                    }
                )
                if speed is not None:
                    df["speed_mps"] = speed
                acc = self._foot_acc(e, side, t)
                if acc is not None:
                    df["foot_acc_up_mps2"] = acc
                df, repairs = clean_trial_frame(
                    df, where, units={"thigh_deg": "deg", "knee_deg": "deg", "ankle_deg": "deg"}, **self.clean_kw
                )
                hs_clean = np.flatnonzero(df["heel_strike"].to_numpy(dtype=bool))
                repairs.update(excluded_strides(df["mode"].to_numpy(dtype=object), hs_clean))
            except TrialError as exc:
                self._skip(where, str(exc))
                continue
            meta = {
                "date": e["date"],
                "ambulation": e["ambulation"],
                "file_stem": ik_path.stem,
                "ik_sensor": ik_path.parent.name,
                "knee_sign": ksign,
                **{k: v for k, v in (subject_meta or {}).items()},
            }
            out.append(
                Trial(
                    data=df,
                    subject=e["subject"],
                    trial=e["name"],
                    side=side,
                    source="camargo2021",
                    rate_hz=float("nan"),
                    path=str(ik_path),
                    meta=meta,
                    repairs=repairs,
                )
            )
        return out
