"""Phase-estimator interface shared by every estimator entry.

An estimator is fitted on per-mode training profiles (``fit(profiles)``, returns self) and
then estimates the phase sample by sample, restarting at each *detected* heel strike:

    result = est.estimate(time_s, thigh_deg, reset_idx, mode_labels)   # batch, vectorised
    online = est.online(mode="LW"); online.update(t_s, thigh_deg, heel_strike)  # streaming

``mode_labels`` (one label per sample) selects the model per cycle when the estimator
was fitted with ``model_by="mode"`` (the paper's protocol: the true label is an oracle);
with ``model_by="global"`` the labels are ignored and one model fitted on all training
cycles is used. Labels without a model of their own fall back to the global model ``"*"``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..trials.profiles import ModeProfile

GLOBAL = "*"
MODEL_BY = ("mode", "global")


@dataclass
class EstimateResult:
    s_hat: np.ndarray  # estimated phase per sample, 0..1 (NaN only where the input is NaN)
    stage: np.ndarray | None = None  # per-sample stage code where the estimator has stages
    extra: dict = field(default_factory=dict)


class PhaseEstimator:
    """Base class: keeps the fitted per-mode models in ``models_`` (label -> model).

    ``signals`` names the trial columns the estimator reads (``thigh_deg`` by default); the
    engine and ``PhaseTracker`` hand it ``select_input`` of them, so an estimator reading
    e.g. ``knee_deg`` needs no change anywhere else.
    """

    name = "base"
    signals: tuple[str, ...] = ("thigh_deg",)
    #: True when ``estimate`` restarts completely at every reset: a segment's output depends
    #: only on its own samples and its first label (no state or history crosses a reset), so
    #: the engine runs a block of trials in one call (every trial start is a reset) instead of
    #: trial by trial; its ``mode_labels`` are then the block's label column as it is (a
    #: pandas categorical or an array: index it, e.g. ``segment_labels(mode_labels, starts)``).
    #: Subclasses that carry anything across resets must set it False.
    segment_local: bool = False
    #: True when the estimator never restarts at a heel strike (its phase runs on by itself and
    #: wraps at 1): its wraps can place the heel strikes (``plant.heel_strike_from=phase``).
    keeps_own_phase: bool = False

    def __init__(self, model_by: str = "mode"):
        if model_by not in MODEL_BY:
            raise ValueError(f"estimator.model_by={model_by!r}: expected one of {MODEL_BY}")
        self.model_by = model_by
        self.models_: dict = {}

    # fitting ------------------------------------------------------------------
    def fit(self, profiles: dict[str, ModeProfile]) -> "PhaseEstimator":
        if GLOBAL not in profiles:
            raise ValueError("fit: profiles need the global entry '*' (build_profiles(add_global=True))")
        keys = [GLOBAL] if self.model_by == "global" else list(profiles)
        self.models_ = {key: self.fit_mode(profiles[key]) for key in keys}
        return self

    def fit_mode(self, profile: ModeProfile):  # pragma: no cover - interface
        raise NotImplementedError

    def model_key(self, label) -> str:
        if self.model_by == "global":
            return GLOBAL
        return label if label in self.models_ else GLOBAL

    def model_for(self, label=None):
        return self.models_[self.model_key(label)]

    def segment_models(self, mode_labels, starts: np.ndarray) -> list[str]:
        """Model key of every segment, chosen by the label at the segment's first sample."""
        codes, names = self.segment_model_codes(mode_labels, starts)
        return np.array(names + [None], dtype=object)[:-1][codes].tolist()

    def segment_model_codes(self, mode_labels, starts: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(code per segment, model keys): segment j uses ``names[codes[j]]``, the model of the
        label at its first sample; ``names`` in order of first use."""
        n_seg = len(starts)
        if mode_labels is None or self.model_by == "global":
            return np.zeros(n_seg, dtype=np.int64), [GLOBAL] if n_seg else []
        from ..trials.recording import label_codes, segment_labels

        codes, distinct = label_codes(segment_labels(mode_labels, starts))
        keys = [self.model_key(m) for m in distinct]
        names = list(dict.fromkeys(keys))
        pos = {k: i for i, k in enumerate(names)}
        return np.array([pos[k] for k in keys], dtype=np.int64)[codes] if keys else codes, names

    # estimation ---------------------------------------------------------------
    def select_input(self, columns):
        """The estimator's input from ``columns`` (name -> array or float): the one signal
        itself, or a ``{name: value}`` dict when it reads several."""
        if len(self.signals) == 1:
            return columns[self.signals[0]]
        return {name: columns[name] for name in self.signals}

    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:  # pragma: no cover
        raise NotImplementedError

    def online(self, mode=None):  # pragma: no cover - interface
        raise NotImplementedError
