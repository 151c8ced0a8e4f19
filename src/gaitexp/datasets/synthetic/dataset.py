"""`dataset=synthetic`: the embedded default dataset, a physiologically grounded gait generator.

Trials (one leg each, side ``R``):

* one per subject and steady mode (``LW``, ``RA``, ``RD``, ``SA``, ``SD``, and the paper's
  ``LW_slow`` 0.8 m/s / ``LW_fast`` 1.2 m/s presets when asked for) with ``strides_per_mode``
  complete strides;
* circuit laps producing the transition strides, as in the hip-exo recordings:
  ``CCW`` = LW-RA, RA, RA-LW, LW, LW-SD, SD, SD-LW, LW and ``CW`` = LW-SA, SA, SA-LW, LW,
  LW-RD, RD, RD-LW, LW, repeated ``strides_per_mode`` times in total (``loops_per_trial`` loops
  per trial file), so every transition has ``strides_per_mode`` strides per subject.

Every trial starts and ends inside a stride (samples before the first heel strike exist).
Same parameters and seed give bit-identical data (numpy Generators seeded from the seed and a
CRC32 of subject/trial names).
"""
from __future__ import annotations

import math

from ...schemas import stage
from ...trials.trial import PAPER_MODES, STEADY_MODES, Trial
from ..base import Dataset
from .generator import CIRCUITS, LW_PRESETS, GenConfig, generate_trial, make_person, rng_for

ALL_MODES = PAPER_MODES + tuple(LW_PRESETS)


@stage("dataset", "synthetic", target="gaitexp.datasets.synthetic.SyntheticDataset")
class SyntheticDataset(Dataset):
    """Synthetic thigh/knee/ankle/foot-acceleration trials; see module docstring.

    Parameters (all have realistic defaults; a default load is ~160 k samples, ~1-3 s)
    ----------
    n_subjects, strides_per_mode : simulated subjects (``SYN01``...) and complete strides per
        mode and subject (steady modes: one trial each; transitions: circuit laps).
    modes : modes generated (None = the 13 paper modes; ``LW_slow``/``LW_fast`` on request).
    subjects : restrict to these subject names.
    rate_hz : sampling rate (any, e.g. 25 as the paper's IMUs, 100, 200).
    speed_mps : LW speed (selects/interpolates the Bovi speed curves and the cadence; ramps
        use it too). ``ramp_incline_deg`` scales the ramp offsets (10 deg nominal).
    retraction_depth : late-swing thigh retraction, 1 = realistic IMU level, 0 = none.
    seed : everything random derives from it (plus CRC32 of subject/trial names).
    subject_scale : between-subject variation (personal pattern, timing, cadence; 0 = all
        subjects identical to the population mean). stride_scale : stride-to-stride shape,
        timing-warp, amplitude and offset variation. stride_time_cv : stride-time CV of LW
        (other modes x ``patterns.CV_FACTOR``). tempo_drift : max fractional stride-time change
        over a trial (speeding up or slowing down). fatigue : max fractional ROM loss over a trial.
    loops_per_trial : circuit loops per circuit trial file. side : leg label.
    noise_deg, acc_noise_mps2 : white sensor noise (angles, foot accelerometer).
    bias_drift_deg_per_sqrt_s : random-walk angle bias (IMU orientation drift; 0 = off).
    quantization_deg, acc_quantization_mps2 : ADC/angle resolution (0 = off).
    dropout_rate_hz, dropout_duration_s, dropout_fill : packet dropouts (onsets per second,
        mean length; ``hold`` repeats the last value, ``nan`` blanks; 0 = off).
    spike_rate_hz, spike_deg : isolated outlier samples on the angles (0 = off).
    impact_acc_mps2, impact_delay_s, toe_off_acc_mps2 : foot heel-strike transient amplitude
        (LW; other modes scaled), its peak delay after contact, push-off bump at toe-off.

    After ``load()``, ``truth_[trial.key]`` holds the exact (continuous-time) heel-strike and
    toe-off times and stride durations of every trial.
    """

    def __init__(
        self,
        n_subjects: int = 4,
        strides_per_mode: int = 16,
        modes: list[str] | None = None,
        subjects: list[str] | None = None,
        rate_hz: float = 100.0,
        speed_mps: float = 1.2,
        ramp_incline_deg: float = 10.0,
        retraction_depth: float = 1.0,
        seed: int = 0,
        subject_scale: float = 1.0,
        stride_scale: float = 1.0,
        stride_time_cv: float = 0.02,
        tempo_drift: float = 0.03,
        fatigue: float = 0.02,
        loops_per_trial: int = 4,
        side: str = "R",
        noise_deg: float = 0.4,
        acc_noise_mps2: float = 0.2,
        bias_drift_deg_per_sqrt_s: float = 0.0,
        quantization_deg: float = 0.0,
        acc_quantization_mps2: float = 0.0,
        dropout_rate_hz: float = 0.0,
        dropout_duration_s: float = 0.05,
        dropout_fill: str = "hold",
        spike_rate_hz: float = 0.0,
        spike_deg: float = 8.0,
        impact_acc_mps2: float = 40.0,
        impact_delay_s: float = 0.01,
        toe_off_acc_mps2: float = 3.0,
    ):
        modes = list(dict.fromkeys(str(m) for m in modes)) if modes else list(PAPER_MODES)
        bad = [m for m in modes if m not in ALL_MODES]
        if bad:
            raise ValueError(f"dataset.modes: unknown mode(s) {bad}; known: {list(ALL_MODES)}")
        if n_subjects < 1 or strides_per_mode < 1:
            raise ValueError("dataset.n_subjects and dataset.strides_per_mode must be >= 1")
        if rate_hz <= 0:
            raise ValueError(f"dataset.rate_hz={rate_hz}: must be > 0")
        if dropout_fill not in ("hold", "nan"):
            raise ValueError(f"dataset.dropout_fill={dropout_fill!r}: 'hold' or 'nan'")
        super().__init__(modes=modes, subjects=subjects)
        self.n_subjects = int(n_subjects)
        self.strides_per_mode = int(strides_per_mode)
        self.seed = int(seed)
        self.side = side
        self.loops_per_trial = max(1, int(loops_per_trial))
        self.cfg = GenConfig(
            rate_hz=rate_hz, speed_mps=speed_mps, ramp_incline_deg=ramp_incline_deg,
            retraction_depth=retraction_depth, subject_scale=subject_scale, stride_scale=stride_scale,
            stride_time_cv=stride_time_cv, tempo_drift=tempo_drift, fatigue=fatigue, noise_deg=noise_deg,
            acc_noise_mps2=acc_noise_mps2, bias_drift_deg_per_sqrt_s=bias_drift_deg_per_sqrt_s,
            quantization_deg=quantization_deg, acc_quantization_mps2=acc_quantization_mps2,
            dropout_rate_hz=dropout_rate_hz, dropout_duration_s=dropout_duration_s, dropout_fill=dropout_fill,
            spike_rate_hz=spike_rate_hz, spike_deg=spike_deg, impact_acc_mps2=impact_acc_mps2,
            impact_delay_s=impact_delay_s, toe_off_acc_mps2=toe_off_acc_mps2,
        )
        self.truth_: dict[str, dict] = {}

    def subject_names(self) -> list[str]:
        names = [f"SYN{i + 1:02d}" for i in range(self.n_subjects)]
        return [s for s in names if self._wants_subject(s)]

    def plan(self) -> list[tuple[str, list[str], float]]:
        """(trial name, stride-mode sequence incl. the partial first/last stride, LW speed)."""
        n = self.strides_per_mode
        out = []
        for m in self.modes:
            if m in STEADY_MODES or m in LW_PRESETS:
                out.append((m, [m] * (n + 2), LW_PRESETS.get(m, self.cfg.speed_mps)))
        for name, loop in CIRCUITS.items():
            if not any(m in self.modes for m in loop if "-" in m):
                continue
            for i in range(math.ceil(n / self.loops_per_trial)):
                loops = min(self.loops_per_trial, n - i * self.loops_per_trial)
                seq = ["LW", "LW"] + list(loop) * loops + ["LW"]
                out.append((f"{name}_{i + 1}", seq, self.cfg.speed_mps))
        return out

    def load(self) -> list[Trial]:
        trials = []
        persons = {}
        for subject in self.subject_names():
            for name, seq, speed in self.plan():
                key = (subject, speed)
                if key not in persons:
                    persons[key] = make_person(self.seed, subject, speed, self.cfg)
                rng = rng_for(self.seed, subject, name, "trial")
                df, truth = generate_trial(persons[key], seq, rng, self.cfg, speed)
                trial = Trial(
                    data=df, subject=subject, trial=name, side=self.side, source="synthetic",
                    rate_hz=float(self.cfg.rate_hz), path="",
                    meta={"seed": self.seed, "speed_mps": float(speed),
                          "retraction_depth": float(self.cfg.retraction_depth)},
                )
                self.truth_[trial.key] = truth
                trials.append(trial)
        return trials
