"""Write the C tracker of one fold of a job folder: sources, replay program, README with footprint."""
from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import fields
from pathlib import Path

import yaml

from .c_source import render_header, render_replay, render_source
from .c_spec import ExportError, TrackerSpec, build_spec
from .c_trigger import online, trigger_spec
from ..engine.fold_models import job_fold_models

FILES = ("gaitexp_tracker.h", "gaitexp_tracker.c", "gaitexp_replay.c")
BUILD = "cc -std=c99 -O2 -Wall -Werror {dir}/*.c -lm -o replay"


def read_job_config(job_dir: Path) -> dict:
    path = Path(job_dir) / "config.yaml"
    if not path.is_file():
        raise ExportError(f"{job_dir}: no config.yaml (not a gaitexp job folder?)")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ExportError(f"{path}: unreadable YAML ({str(exc).splitlines()[0]})") from exc
    if not isinstance(cfg, dict):
        raise ExportError(f"{path}: not a mapping")
    return cfg


def entry_name(group: str, node: dict | None) -> str | None:
    """The config entry (e.g. ``atan2_dot``) a resolved group node came from: same ``_target_``,
    most settings equal to that entry's schema defaults."""
    if not isinstance(node, dict):
        return None
    from ..schemas.registry import register_all

    best, best_score = None, -1
    for (g, name), cls in sorted(register_all().items()):
        if g != group:
            continue
        defaults = {f.name: f.default for f in fields(cls)}
        if defaults.get("_target_") != node.get("_target_"):
            continue
        score = sum(1 for k, v in defaults.items() if k in node and node[k] == v)
        if score > best_score:
            best, best_score = name, score
    return best


def pick_fold(docs: dict[str, dict], fold: str | None) -> dict:
    names = list(docs)
    if fold is None:
        if len(names) == 1:
            return docs[names[0]]
        raise ExportError(f"the job has {len(names)} folds ({', '.join(names)}): pick one with --fold NAME or --fold INDEX")
    if fold in docs:
        return docs[fold]
    if fold.lstrip("-").isdigit() and -len(names) <= int(fold) < len(names):
        return docs[names[int(fold)]]
    raise ExportError(f"--fold {fold}: no such fold (have {', '.join(names)})")


def footprint(out: Path) -> dict | None:
    """sizeof(state) and sizeof(tables) in the double and float32 builds, by a compiled probe (None without cc)."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        return None
    probe = '#include <stdio.h>\n#include "gaitexp_tracker.h"\nint main(void){printf("%lu %lu\\n", gaitexp_state_bytes(), gaitexp_table_bytes());return 0;}\n'
    sizes = {}
    with tempfile.TemporaryDirectory(prefix="gaitexp_probe_") as tmp:
        (Path(tmp) / "probe.c").write_text(probe)
        for build, flags in (("double", []), ("float32", ["-DGAITEXP_FLOAT32"])):
            exe = Path(tmp) / f"probe_{build}"
            cmd = [cc, "-std=c99", "-O2", "-Wall", "-Werror", *flags, f"-I{out}", str(Path(tmp) / "probe.c"),
                   str(out / "gaitexp_tracker.c"), "-lm", "-o", str(exe)]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise ExportError(f"the generated C does not compile ({build}): {proc.stderr.strip().splitlines()[0] if proc.stderr.strip() else proc.returncode}")
            state, tables = (int(v) for v in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split())
            sizes[build] = {"state_bytes": state, "table_bytes": tables}
    return sizes


def export_c(job_dir, out, fold: str | None = None) -> dict:
    """Generate the C tracker of ``fold`` of ``job_dir`` into ``out``; returns what was written."""
    job_dir, out = Path(job_dir), Path(out)
    cfg = read_job_config(job_dir)
    docs = job_fold_models(job_dir)
    doc = pick_fold(docs, fold)
    entries = {g: entry_name(g, cfg.get(g)) for g in ("estimator", "smoother", "controller")}
    for group in entries:
        target = (cfg.get(group) or {}).get("_target_")
        model_class = (doc.get(group) or {}).get("class")
        if target and model_class and target != model_class:
            raise ExportError(f"{job_dir}: config.yaml {group} is {target} but models/ holds {model_class}")
    spec = build_spec(doc, entries, trigger_spec(cfg))
    origin = f"job {job_dir.resolve()}, fold {spec.fold!r}"
    out.mkdir(parents=True, exist_ok=True)
    (out / "gaitexp_tracker.h").write_text(render_header(spec, origin))
    (out / "gaitexp_tracker.c").write_text(render_source(spec, origin))
    (out / "gaitexp_replay.c").write_text(render_replay(spec))
    sizes = footprint(out)
    (out / "README.md").write_text(render_readme(spec, cfg, entries, origin, sizes))
    return {"out": out, "fold": spec.fold, "modes": spec.modes, "footprint": sizes, "entries": entries, "trigger": spec.trigger,
            "inputs": spec.replay_inputs}


def _inputs_text(spec: TrackerSpec) -> str:
    cols = ["`time_s`", "`thigh_deg`"]
    if spec.needs_foot_acc:
        cols.append(f"`{spec.acc_column}` (foot vertical acceleration, +9.8 at rest: the trigger reads it)")
    cols.append("`mode` (the label text)" if spec.needs_mode else "`mode` is not needed (no per-mode model)")
    if not online(spec.trigger):
        cols.append("`heel_strike` (0/1: only echoed to the output; the phase_hmm phase does not read it)"
                    if spec.estimator["name"] == "phase_hmm" else "`heel_strike` (0/1: this tracker has no trigger of its own)")
    return ", ".join(cols) + "."


def _ticks_text(spec: TrackerSpec) -> str:
    if spec.replay_period_s > 0:
        return (f"the controller ticks every {spec.replay_period_s:g} s from the first sample (the job's "
                f"`controller.control_period_s`, as `plant=prosthesis` ran it); a row gets the latest tick at or before it.")
    return "the controller ticks on every row."


def _update_text(spec: TrackerSpec) -> str:
    if online(spec.trigger):
        return (f"gaitexp_phase ph = gaitexp_tracker_update_online(&tr, t_s, thigh_deg, foot_acc_up_mps2, mode);\n"
                f"/* heel strikes: the streaming twin of the job's segmentation={spec.trigger['kind']}, inside the tracker */")
    return "gaitexp_phase ph = gaitexp_tracker_update(&tr, t_s, thigh_deg, heel_strike, mode);"


def _sizes_text(spec: TrackerSpec, sizes: dict | None) -> str:
    if sizes is None:
        return "No C compiler was found at export time; call `gaitexp_state_bytes()` / `gaitexp_table_bytes()` on the target."
    d, f = sizes["double"], sizes["float32"]
    return (f"Measured with a compiled probe (`sizeof`) on the export machine:\n\n"
            f"| build | state (`sizeof(gaitexp_tracker)`) | model tables (`sizeof` of the const table struct) |\n"
            f"|---|---|---|\n"
            f"| double | {d['state_bytes']} B | {d['table_bytes']} B |\n"
            f"| `-DGAITEXP_FLOAT32` | {f['state_bytes']} B | {f['table_bytes']} B |\n\n"
            f"The target's ABI may pad differently: `gaitexp_state_bytes()` and `gaitexp_table_bytes()` return the "
            f"numbers of the build they are compiled in. No heap, no other static data, stack use is a few dozen scalars.")


def render_readme(spec: TrackerSpec, cfg: dict, entries: dict, origin: str, sizes: dict | None) -> str:
    comp = lambda g: f"`{g}={entries.get(g) or '?'}`"  # noqa: E731
    settings = yaml.safe_dump({g: cfg.get(g) for g in ("estimator", "smoother", "controller")}, sort_keys=False).rstrip()
    modes = "\n".join(f"| `GAITEXP_MODE_{i}` | {idx} | `{m}` |" for idx, (i, m) in enumerate(zip(spec.mode_idents, spec.modes)))
    return f"""# gaitexp exported phase tracker

Generated by `gaitexp-export c` from {origin}: {comp('estimator')}, {comp('smoother')},
{comp('controller')}. The per-mode models are the ones that fold fitted (`models/fold_*.json`
of the job folder), stored as `static const` data in `gaitexp_tracker.c`.

C99, no heap allocation, no dependency but `<math.h>`. The recursions are the ones of the
Python streaming twins (`gaitexp.streaming.PhaseTracker`), with the same operation order.
The double build gives the Python numbers to rounding (checked to 1e-9 by
`tests/test_export_c.py`).

## Build and replay-check

```sh
{BUILD.format(dir='.')}              # double
cc -std=c99 -O2 -Wall -Werror -DGAITEXP_FLOAT32 ./*.c -lm -o replay32   # single precision
./replay < trial.csv > phase.csv
```

`trial.csv`: a header line, then one row per sample; columns are found by name: {_inputs_text(spec)}
An empty or `nan` field is a NaN sample; two more columns `knee_deg,ankle_deg` (encoder
angles) add the motor currents to the output. Output: a header, then one row
`s_hat,s_tilde,heel_strike,knee_desired_deg,ankle_desired_deg[,knee_current_a,ankle_current_a]`
per input row (`%.17g`, `%.9g` in the float32 build), from one fresh tracker; {_ticks_text(spec)}
On the device, drop `gaitexp_replay.c` and call the API below.

## API (`gaitexp_tracker.h`)

```c
gaitexp_tracker tr;                                   /* fixed-size state, no pointers */
gaitexp_tracker_init(&tr, GAITEXP_MODE_GLOBAL);
int mode = gaitexp_mode_from_name("LW");              /* label text -> enum; unknown -> GLOBAL */
{_update_text(spec)}
/* ph.s_hat, ph.s_tilde (0..1), ph.rate_per_s (1/s), ph.stage (0 stance, 1 swing, 2 retraction), ph.heel_strike */
gaitexp_command cmd = gaitexp_controller_step(&tr, t_s, knee_deg, ankle_deg);
/* cmd.knee_desired_deg, cmd.ankle_desired_deg, cmd.knee_current_a, cmd.ankle_current_a */
```

* The first sample always restarts the cycle; later ones when {"the trigger fires" if online(spec.trigger) else "`heel_strike` is 1"}.
* `mode` picks the per-mode model at each restart (the virtual constraint reads it at every
  tick); `GAITEXP_MODE_KEEP` keeps the previous one. A label without a model of its own uses
  the global model `*` (index 0).
* A NaN thigh sample gives `s_hat = NaN`; the stage is held and the smoother only predicts.
* A sample whose timestamp is not after the previous one is ignored (`tr.n_ignored` counts
  it) and the previous output is returned.
* `gaitexp_controller_step` is the paper's PD law on the latest phase
  (`virtual_constraint_pd`: `i = Kp (alpha_d - alpha) + Kd (alpha_d_dot - alpha_dot)`, saturated;
  encoder velocity by backward difference, first-order low-pass). With
  `controller=virtual_constraint` there is no current law: desired angles only, currents 0.
  A joint without a fitted constraint gives NaN desired angle and 0 current.
* `-DGAITEXP_FLOAT32` makes every computed quantity `float`; timestamps stay `double`
  (`gaitexp_time`) in both builds (a float32 clock at t = 1 h resolves only ~0.24 ms).

## Modes

| enum | index | label |
|---|---|---|
{modes}

## Memory footprint

{_sizes_text(spec, sizes)}

## Configuration it came from

```yaml
{settings}
```
"""

