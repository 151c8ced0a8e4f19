"""Job results as records, from a pipeline's jobs, a folder of job outputs, or MLflow.

A :class:`JobRecord` is what every table and figure writer reads: a label, the long metrics
table (``mode, subject, signal, metric, value``), the job's config choices and, when kept,
its traces / fitted models / extra frames (e.g. ``phase_bins``).
"""
from __future__ import annotations

import json
import pickle
import re
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml



@dataclass
class JobRecord:
    label: str
    metrics: pd.DataFrame
    choices: dict = field(default_factory=dict)  # group -> entry, e.g. {"estimator": "atan2_int"}
    config: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    dir: Path | None = None
    alt_dirs: list = field(default_factory=list)  # where files the main folder lacks may be (a run's job folder)
    _lookup: dict | None = field(default=None, repr=False, compare=False)

    def file(self, name: str) -> Path | None:
        """The job's file ``name`` (in its folder, else in an alternative folder), or None."""
        for d in [self.dir, *self.alt_dirs]:
            if d is not None and (Path(d) / name).is_file():
                return Path(d) / name
        return None

    def frame(self, name: str) -> pd.DataFrame | None:
        """``<name>.parquet`` of the job (traces, phase_bins, ...), or None if it has none."""
        p = self.file(f"{name}.parquet")
        return None if p is None else pd.read_parquet(p)

    def models(self) -> dict | None:
        p = self.file("models.pkl")
        if p is None:
            return None
        with open(p, "rb") as fh:
            return pickle.load(fh)

    def choice(self, group: str) -> str | None:
        """The config entry of ``group`` this job used (sweep choice, override or target)."""
        if group in self.choices:
            return str(self.choices[group])
        node = self.config.get(group) if isinstance(self.config, dict) else None
        if isinstance(node, dict) and "_target_" in node:
            return target_entry(group, node)
        return None

    @property
    def estimator(self) -> str | None:
        return self.choice("estimator")

    def value(self, mode: str, signal: str, metric: str) -> float | None:
        """Pooled-over-subjects value of one metric (None if the job has no such row)."""
        if self._lookup is None:
            p = self.pooled()
            self._lookup = {(m, s, k): float(v) for m, s, k, v in zip(p["mode"], p["signal"], p["metric"], p["value"])}
        return self._lookup.get((mode, signal, metric))

    def pooled(self) -> pd.DataFrame:
        """Rows pooled over subjects (``subject == "all"``)."""
        m = self.metrics
        return m[m["subject"] == "all"] if "subject" in m else m


def target_entry(group: str, node: dict) -> str:
    """Config entry name of a composed node: the entry of ``conf/<group>/`` with its target whose
    defaults (schema + YAML) agree with the node on the keys where such entries differ."""
    import dataclasses

    from omegaconf import OmegaConf

    from ..schemas.conf_tree import conf_dir
    from ..schemas.registry import _SCHEMAS, _import_all

    if not any(g == group for g, _ in _SCHEMAS):
        _import_all()
    target = node.get("_target_", "")
    entries = {}
    for p in sorted((conf_dir() / group).glob("*.yaml")):
        cls = _SCHEMAS.get((group, p.stem))
        if cls is None or getattr(cls, "_target_", None) != target:
            continue
        d = {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
        own = OmegaConf.to_container(OmegaConf.load(p))
        d.update({k: v for k, v in own.items() if k != "defaults"})
        entries[p.stem] = d
    if len(entries) == 1:
        return next(iter(entries))
    keys = {k for d in entries.values() for k in d}
    discriminating = [k for k in keys if len({repr(d.get(k)) for d in entries.values()}) > 1]
    hits = [n for n, d in entries.items() if all(node.get(k) == d.get(k) for k in discriminating if k in node)]
    if len(hits) == 1:
        return hits[0]
    return target.rsplit(".", 2)[-2] if "." in target else target


_CHOICE = re.compile(r"^\+?([A-Za-z_][\w/]*)=([^\s\[\]{},]+)$")


def choices_from_overrides(overrides) -> dict:
    """Group choices named in Hydra overrides (``estimator=atan2_int`` -> {estimator: atan2_int})."""
    out = {}
    for ov in overrides:
        m = _CHOICE.match(str(ov).strip())
        if m and "." not in m.group(1):
            out[m.group(1).split("/")[-1]] = m.group(2)
    return out


def job_overrides(job_dir: Path) -> list[str]:
    """A job folder's Hydra task overrides: its ``gaitexp_job.json`` (``task_overrides``; older
    records only have them joined by spaces), or Hydra's ``.hydra/overrides.yaml``
    (``hydra.output_subdir=.hydra``, folders of older versions)."""
    ov_file = job_dir / ".hydra" / "overrides.yaml"
    if ov_file.is_file():
        return list(read_yaml(ov_file) or [])
    rec = read_json(job_dir / "gaitexp_job.json")
    if isinstance(rec.get("task_overrides"), list):
        return [str(o) for o in rec["task_overrides"]]
    return str(rec.get("overrides") or "").split()


def records_from_folder(root: Path) -> list[JobRecord]:
    """Every job folder under ``root`` holding a ``metrics.parquet`` (Hydra run/multirun outputs)."""
    root = Path(root)
    found = sorted(root.rglob("metrics.parquet"))
    if not found:
        raise FileNotFoundError(f"no metrics.parquet under {root}")
    records = []
    for mp in found:
        d = mp.parent
        cfg_file = next((f for f in (d / "config.yaml", d / ".hydra" / "config.yaml") if f.is_file()), None)
        cfg = read_yaml(cfg_file) if cfg_file else {}
        overrides = job_overrides(d)
        label = ",".join(overrides) if overrides else (str(d.relative_to(root)) if d != root else d.name)
        records.append(
            JobRecord(label, pd.read_parquet(mp), choices_from_overrides(overrides), cfg or {}, read_json(d / "summary.json"), d)
        )
    return records


_KEY = re.compile(r"^(?P<signal>[^.]+)\.(?P<metric>me|rmse|r)\.(?P<mode>.+)$")
_METRIC = {"me": "ME", "rmse": "RMSE", "r": "r"}


def metrics_from_mlflow_keys(metrics: dict) -> pd.DataFrame:
    rows = []
    for k, v in metrics.items():
        m = _KEY.match(k)
        if m:
            rows.append((m["mode"], "all", m["signal"], _METRIC[m["metric"]], float(v)))
    return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])


def records_from_mlflow(experiment: str, tracking_uri: str | None = None) -> list[JobRecord]:
    """Finished job runs of an MLflow experiment (sweep parent runs skipped)."""
    from mlflow.tracking import MlflowClient

    uri = tracking_uri or f"sqlite:///{Path('outputs/mlflow.db').resolve()}"
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        names = [e.name for e in client.search_experiments()]
        raise LookupError(f"no MLflow experiment {experiment!r} at {uri}; experiments: {', '.join(names) or '(none)'}")
    runs = client.search_runs([exp.experiment_id], filter_string="attributes.status = 'FINISHED'", max_results=5000)
    records, seen = [], {}
    for run in sorted(runs, key=lambda r: r.info.start_time):
        tags = run.data.tags
        if tags.get("gaitexp.kind") == "sweep":
            continue
        metrics = metrics_from_mlflow_keys(run.data.metrics)
        if metrics.empty:
            continue
        overrides = tags.get("gaitexp.overrides", "").split()
        label = tags.get("gaitexp.method") or run.info.run_name or run.info.run_id[:8]
        seen[label] = seen.get(label, 0) + 1
        if seen[label] > 1:
            label = f"{label} #{seen[label]}"
        config = _unflatten(run.data.params)
        records.append(JobRecord(label, metrics, choices_from_overrides(overrides), config, {}, None))
    if not records:
        raise LookupError(f"MLflow experiment {experiment!r} has no finished runs with gaitexp metrics")
    return records


def _unflatten(params: dict) -> dict:
    out: dict = {}
    for k, v in params.items():
        node = out
        parts = k.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                break
        else:
            node[parts[-1]] = v
    return out


def read_yaml(p: Path):
    """A job folder's YAML file (its config, Hydra's overrides), by libyaml's safe loader when
    PyYAML has it: the same documents as ``yaml.safe_load``, ~10x faster on a job config."""
    return yaml.load(p.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def read_json(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return {}
