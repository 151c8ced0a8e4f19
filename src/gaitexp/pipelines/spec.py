"""The pipeline format: one YAML file per pipeline in ``pipelines/`` (like a DVC stage).

::

    description: Table III - three estimators on the paper's own modes
    overrides:            # params: Hydra overrides applied to every job
      - dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]
    sweep:                # multirun axes, expanded as a cartesian product (like `gaitexp -m`)
      estimator: [piecewise_sigmoid, atan2_int, atan2_dot]
    jobs:                 # and/or explicit override sets (label optional), each crossed with the sweep
      - {label: no_retraction, overrides: [estimator.retraction=false]}
    deps:                 # input files fingerprinted for the cache; ${...} = the job's config
      - ${dataset.root}/${dataset.pattern}
    keep: [traces]        # job outputs kept beyond metrics (traces: for curve figures)
    outs:                 # tables/figures written under outputs/pipelines/NAME/
      - {kind: table3, name: table3}
    datasets: [tidy]      # optional: the dataset entries it is meant for (e.g. named real
                          # subjects); `run all` skips it on any other dataset

A pipeline is not a second executor: each job set becomes one Hydra multirun of the
``gaitexp`` app (``job_sets``: the set's overrides + ``key=v1,v2`` sweep strings; Hydra's
sweeper expands them), so every job is an MLflow run with the same identity as the same job
of a CLI sweep. Command-line overrides (``gaitexp-pipeline run NAME dataset=tidy ...``) are
appended to every job.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

KNOWN_KEYS = {"description", "overrides", "sweep", "jobs", "deps", "keep", "outs", "datasets"}


class PipelineError(ValueError):
    """A pipeline file or run that cannot proceed (message says what to fix)."""


@dataclass(frozen=True)
class JobSet:
    """One explicit job set of a pipeline as Hydra multirun overrides (sweeps as ``k=v1,v2``)."""

    label: str
    overrides: tuple[str, ...]
    sweep_keys: tuple[str, ...]

    def job_label(self, job_overrides: list[str]) -> str:
        """Label of one job of this set: the set label + its sweep values (``k=v`` with several axes)."""
        values = {}
        for ov in job_overrides:
            key, _, value = ov.partition("=")
            if key in self.sweep_keys:
                values[key] = value
        parts = [self.label] + [values.get(k, "") if len(self.sweep_keys) == 1 else f"{k}={values.get(k, '')}" for k in self.sweep_keys]
        return ",".join(p for p in parts if p) or "default"


@dataclass
class PipelineSpec:
    name: str
    path: Path
    description: str = ""
    overrides: list[str] = field(default_factory=list)
    sweep: dict[str, list] = field(default_factory=dict)
    jobs: list[dict] = field(default_factory=list)
    deps: list[str] = field(default_factory=list)
    keep: list[str] = field(default_factory=list)
    outs: list[dict] = field(default_factory=list)
    datasets: list[str] = field(default_factory=list)

    def unsuited_dataset(self, extra: list[str] | tuple[str, ...] = ()) -> str | None:
        """The dataset entry the jobs would use, when the pipeline is not meant for it (else None)."""
        if not self.datasets:
            return None
        from ..schemas.conf_tree import default_dataset

        chosen = default_dataset()
        for ov in list(self.overrides) + list(extra):
            key, sep, value = ov.partition("=")
            if sep and key.lstrip("+~") == "dataset":
                chosen = value
        return None if chosen in self.datasets else chosen

    def job_sets(self, extra: list[str] | tuple[str, ...] = ()) -> list[JobSet]:
        """Every job set as Hydra overrides: base + the set's own + sweep strings + ``extra``."""
        sweep = [f"{k}={','.join(_fmt(v) for v in vals)}" for k, vals in self.sweep.items()]
        sets = self.jobs or [{"label": "", "overrides": []}]
        labels = [str(js.get("label", "")) for js in sets]
        if len(set(labels)) != len(labels):
            raise PipelineError(f"pipeline {self.name}: two job sets share a label ({labels})")
        return [
            JobSet(lab, tuple(self.overrides + [str(o) for o in js.get("overrides", [])] + sweep + list(extra)), tuple(self.sweep))
            for lab, js in zip(labels, sets)
        ]

    def n_jobs(self) -> int:
        """Number of jobs (job sets x sweep points)."""
        n = max(len(self.jobs), 1)
        for vals in self.sweep.values():
            n *= len(vals)
        return n


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_fmt(x) for x in v) + "]"
    return str(v)


def load_spec(path: Path) -> PipelineSpec:
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise PipelineError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(raw, dict):
        raise PipelineError(f"{path}: a pipeline file is a mapping with keys {sorted(KNOWN_KEYS)}")
    unknown = set(raw) - KNOWN_KEYS
    if unknown:
        raise PipelineError(f"{path}: unknown key(s) {sorted(unknown)} (allowed: {sorted(KNOWN_KEYS)})")
    sweep = raw.get("sweep") or {}
    if not isinstance(sweep, dict) or not all(isinstance(v, list) and v for v in sweep.values()):
        raise PipelineError(f"{path}: 'sweep' maps a config key to a non-empty list of values")
    jobs = raw.get("jobs") or []
    for j in jobs:
        if not isinstance(j, dict) or not isinstance(j.get("overrides", []), list):
            raise PipelineError(f"{path}: every entry of 'jobs' is {{label: ..., overrides: [...]}}")
    outs = raw.get("outs") or []
    for o in outs:
        if not isinstance(o, dict) or "kind" not in o:
            raise PipelineError(f"{path}: every entry of 'outs' needs a 'kind' (got {o!r})")
    return PipelineSpec(
        name=path.stem,
        path=path,
        description=str(raw.get("description", "")).strip(),
        overrides=[str(x) for x in raw.get("overrides") or []],
        sweep={str(k): list(v) for k, v in sweep.items()},
        jobs=jobs,
        deps=[str(x) for x in raw.get("deps") or []],
        keep=[str(x) for x in raw.get("keep") or []],
        outs=outs,
        datasets=[str(x) for x in raw.get("datasets") or []],
    )


def pipelines_dir() -> Path:
    """The project's ``pipelines/`` folder (beside ``conf/``)."""
    from ..schemas.conf_tree import conf_dir

    return conf_dir().parent / "pipelines"


def available(root: Path | None = None) -> dict[str, Path]:
    root = Path(root) if root else pipelines_dir()
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}


def find_spec(name: str, root: Path | None = None) -> PipelineSpec:
    specs = available(root)
    if name not in specs:
        p = Path(name)
        if p.suffix in (".yaml", ".yml") and p.is_file():
            return load_spec(p)
        raise PipelineError(f"no pipeline {name!r}; available: {', '.join(specs) or '(none)'}")
    return load_spec(specs[name])
