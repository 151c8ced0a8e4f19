"""The pipeline format: one YAML file per pipeline in ``pipelines/`` (like a DVC stage).

::

    description: Table III - three estimators on the paper's own modes
    overrides:            # params: Hydra overrides applied to every job
      - dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]
    sweep:                # multirun axes, expanded as a cartesian product (like `gaitexp -m`)
      estimator: [piecewise_sigmoid, atan2_int, atan2_dot]
    jobs:                 # and/or explicit override sets, one job each (label optional)
      - {label: no_retraction, overrides: [estimator.retraction=false]}
    deps:                 # input files fingerprinted for the cache; ${...} = the job's config
      - ${dataset.root}/${dataset.pattern}
    keep: [traces]        # job outputs kept beyond metrics (traces: for curve figures)
    outs:                 # tables/figures written under outputs/pipelines/NAME/
      - {kind: table3, name: table3}

With both ``sweep`` and ``jobs``, every job is crossed with every sweep point. Command-line
overrides (``gaitexp-pipeline run NAME dataset=tidy ...``) are appended to every job.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import yaml

KNOWN_KEYS = {"description", "overrides", "sweep", "jobs", "deps", "keep", "outs"}


class PipelineError(ValueError):
    """A pipeline file or run that cannot proceed (message says what to fix)."""


@dataclass(frozen=True)
class JobSpec:
    label: str
    overrides: tuple[str, ...]
    # the sweep choices of this job, e.g. {"estimator": "atan2_int"} (for table labels)
    choices: dict = field(default_factory=dict, hash=False, compare=False)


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

    def expand(self, extra: list[str] | tuple[str, ...] = ()) -> list[JobSpec]:
        """All jobs: (explicit job sets or one empty set) x sweep product, + extra overrides."""
        base = list(self.overrides)
        sets = self.jobs or [{"label": "", "overrides": []}]
        axes = list(self.sweep.items())
        points = list(itertools.product(*[[(k, _fmt(v)) for v in vals] for k, vals in axes])) or [()]
        out, seen = [], set()
        for js in sets:
            for point in points:
                sweep_ov = [f"{k}={v}" for k, v in point]
                label_parts = [js.get("label", "")] + [v if len(axes) == 1 else f"{k}={v}" for k, v in point]
                label = ",".join(p for p in label_parts if p) or "default"
                if label in seen:
                    raise PipelineError(f"pipeline {self.name}: two jobs are labelled {label!r}")
                seen.add(label)
                ov = tuple(base + list(js.get("overrides", [])) + sweep_ov + list(extra))
                choices = {**js.get("choices", {}), **dict(point)}
                out.append(JobSpec(label=label, overrides=ov, choices=choices))
        return out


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
    )


def pipelines_dir() -> Path:
    """The project's ``pipelines/`` folder (beside ``conf/``)."""
    from ..app import conf_dir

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
