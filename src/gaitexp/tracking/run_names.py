"""Short, readable names of jobs: the one naming rule for MLflow runs, tables and figures.

A job of a sweep is named by the values that vary in its sweep, joined by `` · ``
(``atan2_int · kalman_adaptive``, ``seed=2``); a single run by its estimator and smoother
and whatever else it overrides (``piecewise_sigmoid · kalman`` when nothing is). Group
choices appear as the entry name, value overrides as ``last_key=value`` (the full key
when two keys share their last part; a path as its file name). ``tracking.*``,
``hydra.*``, ``figures.*`` and ``cache.*`` keys never appear: they cannot change a job's
numbers. A sweep's job on other data than the default also names its dataset (the
``dataset`` entry other than ``conf/config.yaml``'s default, and ``dataset.root``, that it
overrides), so it never shares its name with the job of the same stages on the default
data in the same experiment.

For other code (tables, legends)::

    from gaitexp.tracking.run_names import run_name, distinct_names
    run_name(["estimator=atan2_int", "smoother=kalman"], varying=["estimator"])  # 'atan2_int'
    distinct_names([job1_overrides, job2_overrides, ...])  # names for a set of jobs

``job_overrides`` are Hydra override strings (``task_overrides`` of a job folder's ``gaitexp_job.json``).
"""
from __future__ import annotations

import functools
import json
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path

SEP = " · "
SWEEP_AXES_FILE = "gaitexp_sweep_axes.json"
STAGES = ("dataset", "segmentation", "estimator", "smoother", "controller", "plant", "evaluation")
NAME_FIRST = ("estimator", "smoother")  # single runs always name these two
HIDDEN_PREFIXES = ("tracking", "hydra", "figures", "cache")
DATA_KEYS = ("dataset", "dataset.root")  # which data a job reads: a sweep's job names them too
MAX_VALUE_CHARS = 28


def hidden(key: str) -> bool:
    """Keys that never name a run (where results are stored, Hydra's own settings, plots, the cache)."""
    head = key.lstrip("+~").replace("/", ".").split(".", 1)[0]
    return head in HIDDEN_PREFIXES


def _format_value(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_format_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_format_value(v)}" for k, v in value.items()) + "}"
    text = str(value)
    if "/" in text and not text.startswith("["):  # a path or URI: its last part
        text = text.rstrip("/").rsplit("/", 1)[-1] or text
    return text if len(text) <= MAX_VALUE_CHARS else text[: MAX_VALUE_CHARS - 1] + "…"


def parse_overrides(overrides: Sequence[str]) -> dict[str, str]:
    """Override strings -> ``{key: display value}`` (sweep values joined by ``,``; hidden keys dropped).
    Parsed once per list in a process (a job is named several times), each string once (Hydra's
    parser: ~0.5 ms a string; the jobs of a sweep share all their overrides but one or two)."""
    return dict(_parsed(tuple(overrides)))


@functools.lru_cache(maxsize=1024)
def _parsed(overrides: tuple[str, ...]) -> dict[str, str]:
    out: dict[str, str] = {}
    for override in overrides:
        entry = _parsed_one(override)
        if entry is not None:
            out[entry[0]] = entry[1]
    return out


@functools.lru_cache(maxsize=4096)
def _parsed_one(override: str) -> tuple[str, str] | None:
    """(key, display value) of one override string, None for a hidden key; Hydra's parse error as is."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    (o,) = OverridesParser.create().parse_overrides([override])
    key = o.key_or_group
    if hidden(key):
        return None
    if o.is_sweep_override():
        return key, ",".join(o.sweep_string_iterator())
    if o.is_delete():
        return key, "~"
    return key, _format_value(o.value())


def _default_data(key: str, value: str) -> bool:
    """``dataset=<the default entry of conf/config.yaml>``: the default data, not named."""
    from ..schemas.conf_tree import default_dataset

    return key == "dataset" and value == default_dataset()


def _is_group(key: str, groups: Collection[str]) -> bool:
    return key in groups or key in STAGES or key == "experiment" or "/" in key


def _short_keys(keys: Sequence[str], groups: Collection[str]) -> dict[str, str]:
    """Value key -> its last part, or the full key where last parts collide."""
    last = {k: k.rsplit(".", 1)[-1] for k in keys if not _is_group(k, groups)}
    clash = {v for v in last.values() if list(last.values()).count(v) > 1}
    return {k: (k if v in clash else v) for k, v in last.items()}


def _label(items: Sequence[tuple[str, str]], groups: Collection[str]) -> str:
    short = _short_keys([k for k, _ in items], groups)
    parts = [v if _is_group(k, groups) else f"{short[k]}={v}" for k, v in items]
    return SEP.join(parts)


def run_name(
    overrides: Sequence[str],
    choices: Mapping[str, str] | None = None,
    varying: Collection[str] | None = None,
    name_data: bool = False,
) -> str:
    """Name of one job.

    ``overrides``: the job's override strings; ``choices``: its group choices (Hydra's
    ``runtime.choices``; only used for single runs); ``varying``: the keys that vary in its
    sweep (None: a single run, named by estimator · smoother + its other overrides);
    ``name_data``: a sweep's job also names the ``DATA_KEYS`` it overrides (after the varying values).
    """
    values = parse_overrides(overrides)
    groups = set(choices or ()) | set(STAGES)
    if varying is not None:
        keys = [k for k in values if k in set(varying)]
        if keys:
            keys += [k for k in DATA_KEYS if name_data and k in values and k not in keys and not _default_data(k, values[k])]
            return _label([(k, values[k]) for k in keys], groups)
        # nothing varies (a one-job sweep): name it like a single run
    choices = dict(choices or {})
    items = [(g, values.get(g, choices.get(g))) for g in NAME_FIRST if values.get(g, choices.get(g))]
    items += [(k, v) for k, v in values.items() if k not in NAME_FIRST]
    return _label(items, groups) or "default"


def varying_keys(jobs: Sequence[Sequence[str]]) -> list[str]:
    """Keys whose value differs between the jobs (in first-seen order)."""
    return _varying([parse_overrides(j) for j in jobs])


def _varying(parsed: Sequence[Mapping[str, str]]) -> list[str]:
    keys: list[str] = []
    for p in parsed:
        keys += [k for k in p if k not in keys]
    return [k for k in keys if len({p.get(k) for p in parsed}) > 1]


def distinct_names(jobs: Sequence[Sequence[str]], choices: Sequence[Mapping[str, str]] | None = None) -> list[str]:
    """One name per job of a set (a sweep, a report table): varying values, made unique with ``#i``."""
    varying = varying_keys(jobs) if len(jobs) > 1 else None
    names = [run_name(j, (choices[i] if choices else None), varying) for i, j in enumerate(jobs)]
    return make_unique(names)


def make_unique(names: Sequence[str]) -> list[str]:
    """Append ``#2``, ``#3``, ... to repeated names (the first keeps its name)."""
    seen: dict[str, int] = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n} #{seen[n]}")
    return out


# sweep axes: written once by the sweep's driver, read by every job ------------------------
def sweep_axes(task_overrides: Sequence[str], sweeper_params: Mapping[str, str] | None = None) -> dict:
    """``{"varying": [keys with several values], "fixed": {key: value}}`` of a multirun's overrides."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    args = [f"{k}={v}" for k, v in (sweeper_params or {}).items()] + list(task_overrides)
    varying: list[str] = []
    fixed: dict[str, str] = {}
    swept: dict[str, str] = {}
    for o in OverridesParser.create().parse_overrides(args):
        key = o.key_or_group
        if hidden(key):
            continue
        if o.is_sweep_override():
            vals = list(o.sweep_string_iterator())
            if len(vals) > 1 and key not in varying:
                varying.append(key)
            swept[key] = ",".join(vals)
        elif not o.is_delete():
            fixed[key] = _format_value(o.value())
    return {"varying": varying, "swept": swept, "fixed": {k: v for k, v in fixed.items() if k not in swept}}


def job_list_axes(jobs: Sequence[Sequence[str]]) -> dict:
    """:func:`sweep_axes` of an explicit job list (``hydra/sweeper=job_list``): the keys whose
    value differs between the jobs vary; the others are fixed. Jobs of several MLflow
    experiments (``name=``, e.g. ``gaitexp-pipeline run all``) also get ``varying_by_name``:
    the keys that vary between the jobs of each experiment, which name its runs."""
    parsed = [parse_overrides(j) for j in jobs]  # once per job (the override parser is slow)
    varying = [k for k in _varying(parsed) if not hidden(k)] if len(jobs) > 1 else []
    fixed = {k: v for k, v in parsed[0].items() if k not in varying and not hidden(k)} if parsed else {}
    axes = {"varying": varying, "swept": {}, "fixed": fixed}
    groups: dict[str, list] = {}
    for p in parsed:
        groups.setdefault(p.get("name", ""), []).append(p)
    if len(groups) > 1:
        across = [k for k in varying if k != "name"]  # a lone job of its experiment: what varies in the list
        axes["varying_by_name"] = {
            name: [k for k in _varying(group) if not hidden(k)] if len(group) > 1 else across
            for name, group in groups.items()
        }  # fmt: skip
    return axes


def write_sweep_axes(sweep_dir: Path, axes: dict) -> None:
    sweep_dir.mkdir(parents=True, exist_ok=True)
    (sweep_dir / SWEEP_AXES_FILE).write_text(json.dumps(axes, indent=2))


def read_sweep_axes(sweep_dir: Path | None) -> dict | None:
    if sweep_dir is None:
        return None
    f = Path(sweep_dir) / SWEEP_AXES_FILE
    try:
        return json.loads(f.read_text())
    except (OSError, json.JSONDecodeError):
        return None


# the job in progress (Hydra task) -----------------------------------------------------------
def hydra_choices() -> dict[str, str]:
    """Group choices of the running Hydra job (``{}`` outside one); ``hydra/*`` and tracking left out."""
    try:
        from hydra.core.hydra_config import HydraConfig

        if not HydraConfig.initialized():
            return {}
        choices = dict(HydraConfig.get().runtime.choices)
    except Exception:
        return {}
    return {k: str(v) for k, v in choices.items() if v is not None and not hidden(k)}


def current_job_name() -> str:
    """Name of the running Hydra job (``""`` outside one): what its MLflow run is called."""
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        if not HydraConfig.initialized():
            return ""
        hc = HydraConfig.get()
        overrides = list(hc.overrides.task)
        multirun = hc.mode == RunMode.MULTIRUN
        sweep_dir = Path(hc.sweep.dir) if multirun else None
    except Exception:
        return ""
    return job_name(overrides, hydra_choices(), sweep_dir)


def job_name(overrides: Sequence[str], choices: Mapping[str, str], sweep_dir: Path | None) -> str:
    """A job's run name: by its sweep's varying keys in a multirun (file written by the driver),
    and the data it reads where that is not the default."""
    varying = None
    if sweep_dir is not None:
        axes = read_sweep_axes(sweep_dir)
        varying = axes["varying"] if axes else [k for k in parse_overrides(overrides)]
        by_name = (axes or {}).get("varying_by_name") or {}
        name = parse_overrides(overrides).get("name", "")
        if name in by_name:  # named like the other runs of its experiment
            varying = by_name[name]
    return run_name(overrides, choices, varying, name_data=sweep_dir is not None)


def stage_params(cfg, choices: Mapping[str, str]) -> dict[str, str]:
    """MLflow params naming each stage's chosen entry (``estimator`` = ``atan2_int``) and ``model_by`` in force."""
    params = {g: str(choices[g]) for g in STAGES if g in choices}
    if "experiment" in choices:
        params["experiment"] = str(choices["experiment"])
    params["model_by"] = model_by_in_force(cfg)
    return params


def model_by_in_force(cfg) -> str:
    """The top-level ``model_by`` if set, else the components' own (one value, or ``estimator:mode ...``)."""
    top = cfg.get("model_by") if hasattr(cfg, "get") else None
    if top is not None:
        return str(top)
    own = {}
    for g in ("estimator", "smoother", "controller"):
        node = cfg.get(g) if hasattr(cfg, "get") else None
        if node is not None and "model_by" in node:
            own[g] = str(node.get("model_by"))
    values = set(own.values())
    if len(values) == 1:
        return values.pop()
    return " ".join(f"{g}:{v}" for g, v in own.items()) or "None"
