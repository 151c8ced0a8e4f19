"""Python API for notebooks and scripts: the CLI's job, a composed config, or objects.

    import gaitexp
    cfg = gaitexp.compose(["estimator=time_based"])          # typed config, as the CLI composes it
    r = gaitexp.run(["estimator=atan2_dot"])                  # the CLI job: files + MLflow run
    r.metrics.head()                                          # long table of metrics.parquet
    r = gaitexp.evaluate(PiecewiseSigmoidEstimator(), KalmanSmoother(), trials, protocol="loso")

``run`` goes through the same code as ``gaitexp`` on the shell (compose, compute, write the
job folder once, log one MLflow run); ``evaluate`` is the computation alone on stages built
in Python (each fold fits a fresh copy of the objects given).
"""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

PROTOCOLS = {"in_sample": "InSample", "loso": "LeaveOneSubjectOut"}


def compose(overrides: list[str] | None = None, return_hydra_config: bool = False) -> DictConfig:
    """The job config the CLI would compose for ``overrides`` (Hydra's compose API)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from ..schemas.conf_tree import conf_dir
    from .app import _register_resolvers
    from ..schemas import register_all

    register_all()
    _register_resolvers()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3", job_name="gaitexp"):
        return hydra_compose("config", overrides=list(overrides or []), return_hydra_config=return_hydra_config)


def run(overrides: list[str] | None = None, output_dir: str | Path | None = None):
    """Run one job exactly as ``gaitexp OVERRIDES`` does and return its ``JobResult``.

    The job folder (``hydra.run.dir``, or ``output_dir``) gets the same files and the job
    is logged as one MLflow run (``tracking=none`` turns that off)."""
    from ..tracking.job_runner import execute_job

    overrides = list(overrides or [])
    full = compose(overrides, return_hydra_config=True)
    out = Path(output_dir) if output_dir is not None else Path(str(full.hydra.run.dir))
    choices = OmegaConf.to_container(full.hydra.runtime.choices, resolve=True)
    cfg = OmegaConf.masked_copy(full, [k for k in full if k != "hydra"])
    ctx = {
        "output_dir": out, "sweep_dir": None, "overrides": " ".join(overrides), "task_overrides": overrides, "job_num": 0,
        "multirun": False,
        "choices": {k: v for k, v in choices.items() if not k.startswith("hydra")},
    }  # fmt: skip
    outcome = execute_job(cfg, ctx)
    return outcome.result


def evaluate(estimator, smoother, trials, protocol="in_sample", controller=None, segmenter=None, plant=None,
             modes: list[str] | None = None):
    """Fit and score already-built (unfitted) stages on ``trials`` (a list of ``Trial``).

    ``protocol``: ``"in_sample"`` (the paper's), ``"loso"`` or a protocol object;
    ``controller`` defaults to ``VirtualConstraints()``, ``segmenter`` to the recorded heel
    strikes, ``plant`` to open loop; ``modes``: the modes to score (default: paper modes present).
    Returns the ``JobResult`` the CLI job would compute (no files, no tracking)."""
    from ..control.virtual_constraints import VirtualConstraints
    from ..datasets.base import Dataset
    from ..evaluation import protocols as P
    from ..engine.job import evaluate_stages
    from ..engine.stages import Stages
    from ..plant.none import NoPlant
    from ..segmentation.events import EventSegmenter

    if isinstance(protocol, str):
        if protocol not in PROTOCOLS:
            raise ValueError(f"evaluate: protocol={protocol!r}: use one of {sorted(PROTOCOLS)} or a protocol object")
        protocol = getattr(P, PROTOCOLS[protocol])()
    stages = Stages(estimator, smoother, controller or VirtualConstraints(), plant or NoPlant())
    return evaluate_stages(stages, list(trials), protocol, segmenter or EventSegmenter(), Dataset(modes=modes))
