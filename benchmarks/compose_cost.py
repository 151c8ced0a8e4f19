"""What one Hydra compose of a job's config costs, and how much of it gaitexp's typed schemas are.

    python benchmarks/compose_cost.py [--composes 30] [--repeats 3] [--publish docs/results/tables]

Every sweep job is composed by Hydra in its worker (and, with the basic sweeper, once more in
the driver); Hydra's joblib launcher also pickles its global state (the ConfigStore with every
schema) into each job it dispatches. For each of four configs, in a fresh Python process per
run (sources alternating run by run), after one warm-up compose: the mean seconds of
``--composes`` composes (``return_hydra_config=True``, one ``seed`` override each, as a
launcher's worker composes a job) and their CPU time (the steadier figure on a busy machine),
and the size and mean cloudpickle round trip (dumps +
loads, ten after a first) of ``Singleton.get_state()``:

- ``gaitexp``: ``conf/`` as it is, the schemas registered (what every job pays);
- ``no schemas``: a copy of ``conf/`` with every schema (``/schema/...``, ``base_config``) taken out of the defaults
  lists and no schema registered: what dropping the compose-time typed schemas would leave
  (not the same config: keys only a schema declares are missing);
- ``no schemas, store filled``: the same copy with the schemas registered but unused: the
  cost of the ConfigStore's size alone (Hydra deep-copies it in every compose);
- ``one-key app``: ``a: 1``, Hydra's own config only (the floor of any compose).

The median run per config is printed, and with ``--publish DIR`` written to
``DIR/compose_cost/compose_cost.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
import cloudpickle
from hydra import compose, initialize_config_dir
from hydra.core.singleton import Singleton
conf, register, n, seed_key = sys.argv[1], sys.argv[2] == "1", int(sys.argv[3]), sys.argv[4]
if register:
    from gaitexp.schemas import register_all
    register_all()
with initialize_config_dir(conf, version_base="1.3"):
    compose("config", [f"{seed_key}=0"], return_hydra_config=True)
    t, c = time.perf_counter(), time.process_time()
    for i in range(n):
        compose("config", [f"{seed_key}={i + 1}"], return_hydra_config=True)
    compose_s, compose_cpu_s = (time.perf_counter() - t) / n, (time.process_time() - c) / n
    state = Singleton.get_state()
    blob = cloudpickle.dumps(state)
    t = time.perf_counter()
    for _ in range(10):
        cloudpickle.loads(cloudpickle.dumps(state))
    print(json.dumps({"compose_s": compose_s, "compose_cpu_s": compose_cpu_s, "state_bytes": len(blob), "state_round_trip_s": (time.perf_counter() - t) / 10}))
"""

VARIANTS = {  # name: (what it composes, conf folder key, register the schemas, seed override key)
    "gaitexp": ("conf/ as it is, schemas registered", "conf", True, "seed"),
    "no schemas": ("conf/ without the schema defaults, none registered", "stripped", False, "seed"),
    "no schemas, store filled": ("the same, the schemas registered but unused", "stripped", True, "seed"),
    "one-key app": ("`a: 1`: Hydra's own config only", "one_key", False, "+seed"),
}


def stripped_conf(dest: Path) -> Path:
    """A copy of ``conf/`` whose defaults lists no longer name the schemas."""
    shutil.copytree(ROOT / "conf", dest)
    for path in dest.rglob("*.yaml"):
        text = path.read_text()
        new = re.sub(r"^\s*- (base_\w+|/schema/[\w/]+@_here_)\s*\n", "", text, flags=re.M)
        if new != text:
            path.write_text(new)
    return dest


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--composes", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--publish", type=Path, default=None, help="write the table under this folder (docs/results/tables)")
    args = ap.parse_args()
    runs: dict[str, list[dict]] = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        one_key = Path(tmp) / "one_key"
        one_key.mkdir()
        (one_key / "config.yaml").write_text("a: 1\n")
        folders = {"conf": ROOT / "conf", "stripped": stripped_conf(Path(tmp) / "stripped"), "one_key": one_key}
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "PYTHONWARNINGS": "ignore"}
        for _ in range(args.repeats):
            for name, (_, folder, register, seed_key) in VARIANTS.items():
                argv = [sys.executable, "-c", CHILD, str(folders[folder]), "1" if register else "0", str(args.composes), seed_key]
                res = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
                runs[name].append(json.loads(res.stdout.strip().splitlines()[-1]))
    lines = ["| config | what it composes | one compose: median (runs) | its CPU time | Hydra's state per dispatched job: size, pickle + unpickle |",
             "|---|---|---|---|---|"]  # fmt: skip
    for name, (what, *_) in VARIANTS.items():
        r = runs[name]
        median = sorted(r, key=lambda x: x["compose_s"])[len(r) // 2]
        each = ", ".join(f"{x['compose_s'] * 1000:.0f}" for x in r)
        state = f"{median['state_bytes'] / 1000:.0f} kB, {statistics.median(x['state_round_trip_s'] for x in r) * 1000:.1f} ms"
        lines.append(f"| {name} | {what} | {median['compose_s'] * 1000:.0f} ms ({each}) | {median['compose_cpu_s'] * 1000:.0f} ms | {state} |")
    print("\n".join(lines))
    if args.publish is not None:
        print("published", publish_table(args.publish, "compose_cost", "compose_cost", lines, Path(__file__).name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
