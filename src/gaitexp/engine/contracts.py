"""Stage contracts: what the engine calls on every stage of a job, written down once.

Each stage is a ``typing.Protocol`` (checked structurally, ``isinstance`` works); the
optional parts have defaults in the stage's base class, so the engine calls them directly
instead of probing with ``hasattr``:

==============  ==================================  =============================================
stage           base class                          optional parts (default)
==============  ==================================  =============================================
dataset         ``datasets.base.Dataset``           ``skipped_`` (``[]``), ``repairs_`` (``{}``)
segmenter       ``segmentation.base.Segmenter``     ``report_`` (``{}``)
estimator       ``estimators.base.PhaseEstimator``  ``signals`` (``("thigh_deg",)``), ``select_input``
smoother        ``smoothers.base.PhaseSmoother``    --
controller      ``control.VirtualConstraints``      ``online()`` (for closed loop / streaming)
plant           ``plant.base.Plant``                ``closed_loop`` (``False``)
protocol        ``evaluation.protocols.EvaluationProtocol``
                                                    ``scored_modes``, ``labels_for``, ``extra_metrics``
==============  ==================================  =============================================

Streaming twins (``estimator.online(mode)``, ``smoother.online(mode)``): one sample in,
O(1) work, the same recursion as the batch path:

* ``OnlineEstimator.update(t_s, x, heel_strike, mode) -> (s_hat, stage)`` where ``x`` is
  the estimator's input sample (``select_input`` of the sample's signals: a float for one
  signal, a ``{name: float}`` mapping for several);
* ``OnlineSmoother.update(t_s, s_hat, heel_strike, mode) -> (s_tilde, rate_per_s)``.

The batch calls see one *recording segment* at a time (a trial, or the part of a trial
between two recording breaks, :mod:`gaitexp.trials.recording`): no state crosses a trial boundary.
"""
from __future__ import annotations

from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np
import pandas as pd


@runtime_checkable
class DatasetStage(Protocol):
    modes: list[str] | None
    skipped_: list[dict]
    repairs_: dict[str, int]

    def load(self) -> list: ...


@runtime_checkable
class SegmenterStage(Protocol):
    report_: dict[str, float]

    def detect(self, trial) -> np.ndarray: ...


@runtime_checkable
class OnlineEstimator(Protocol):
    def update(self, t_s: float, x: Any, heel_strike: bool, mode: Any) -> tuple[float, int]: ...


@runtime_checkable
class EstimatorStage(Protocol):
    model_by: str
    signals: tuple[str, ...]

    def fit(self, profiles: dict) -> "EstimatorStage": ...

    def select_input(self, columns: Mapping[str, Any]) -> Any: ...

    def estimate(self, time_s: np.ndarray, x: Any, reset_idx: np.ndarray, mode_labels=None): ...

    def online(self, mode=None) -> OnlineEstimator: ...


@runtime_checkable
class OnlineSmoother(Protocol):
    def update(self, t_s: float, s_hat: float, heel_strike: bool, mode: Any) -> tuple[float, float]: ...


@runtime_checkable
class SmootherStage(Protocol):
    model_by: str

    def fit(self, profiles: dict) -> "SmootherStage": ...

    def smooth(self, time_s: np.ndarray, s_hat: np.ndarray, reset_idx: np.ndarray, mode_labels=None): ...

    def online(self, mode=None) -> OnlineSmoother: ...


@runtime_checkable
class ControllerStage(Protocol):
    model_by: str

    def fit(self, profiles: dict) -> "ControllerStage": ...

    def desired(self, joint: str, s: np.ndarray, labels=None) -> np.ndarray: ...


@runtime_checkable
class PlantStage(Protocol):
    closed_loop: bool

    def simulate(self, block: dict, controller, estimator, smoother) -> dict[str, np.ndarray]: ...


@runtime_checkable
class ProtocolStage(Protocol):
    name: str

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]: ...

    def scored_modes(self, dataset, trials: list) -> list[str]: ...

    def labels_for(self, component, labels): ...

    def extra_metrics(self, traces: pd.DataFrame) -> pd.DataFrame: ...
