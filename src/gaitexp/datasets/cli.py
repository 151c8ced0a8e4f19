"""``gaitexp-data``: dataset utilities (subcommands; add yours with ``_register``).

    gaitexp-data synth --out DIR [--seed N] [--subjects N] [--strides N] [--rate-hz F]
    gaitexp-data validate --out DIR [--reference ../shared/data] [--data DIR | synth options]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable

_COMMANDS: dict[str, tuple[Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


def _register(name: str, help: str):
    def deco(fn):
        def add(sub):
            p = sub.add_parser(name, help=help, description=help)
            fn.configure(p)
            p.set_defaults(_run=fn)

        _COMMANDS[name] = add
        return fn

    return deco


def _synth_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("generator")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--subjects", type=int, default=4, help="number of simulated subjects")
    g.add_argument("--strides", type=int, default=16, help="strides per mode and subject")
    g.add_argument("--rate-hz", type=float, default=100.0)
    g.add_argument("--modes", nargs="*", default=None, help="modes to generate (default: all 13 paper modes)")
    g.add_argument("--speed", type=float, default=1.2, help="LW walking speed, m/s")
    g.add_argument("--retraction-depth", type=float, default=1.0)
    g.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="any other SyntheticDataset parameter, e.g. noise_deg=0.5 spike_rate_hz=0.1")


def _dataset_from(args):
    from .synthetic import SyntheticDataset

    kw = dict(seed=args.seed, n_subjects=args.subjects, strides_per_mode=args.strides, rate_hz=args.rate_hz,
              modes=args.modes or None, speed_mps=args.speed, retraction_depth=args.retraction_depth)
    for item in args.set:
        key, _, val = item.partition("=")
        try:
            kw[key] = json.loads(val)
        except ValueError:
            kw[key] = val
    return SyntheticDataset(**kw), kw


def write_tidy(trials, out: str | Path, params: dict | None = None) -> list[Path]:
    """Write trials as ``<subject>_<trial>_<side>.parquet`` with JSON ``curation`` metadata."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for tr in trials:
        data = tr.data
        if isinstance(data["mode"].dtype, pd.CategoricalDtype):  # the file format's mode is a string column
            data = data.assign(mode=data["mode"].astype(str))
        table = pa.Table.from_pandas(data, preserve_index=False)
        meta = {"subject": tr.subject, "trial": tr.trial, "side": tr.side, "source": tr.source,
                "rate_hz": tr.rate_hz, **{k: v for k, v in tr.meta.items() if isinstance(v, (str, int, float))}}
        if params is not None:
            meta["generator"] = params
        md = dict(table.schema.metadata or {})
        md[b"curation"] = json.dumps(meta, sort_keys=True, default=str).encode()
        table = table.replace_schema_metadata(md)
        path = out / f"{tr.subject}_{tr.trial}_{tr.side}.parquet"
        pq.write_table(table, path)
        paths.append(path)
    return paths


def _cmd_synth(args) -> int:
    ds, kw = _dataset_from(args)
    trials = ds.load()
    paths = write_tidy(trials, args.out, params={**kw, "generator": "gaitexp.datasets.synthetic"})
    n = sum(len(t) for t in trials)
    hs = sum(len(t.heel_strike_idx) for t in trials)
    print(f"wrote {len(paths)} trials ({n} samples, {hs} heel strikes) to {args.out}")
    return 0


_cmd_synth.configure = lambda p: (p.add_argument("--out", required=True, help="output folder"), _synth_options(p))
_register("synth", "generate the synthetic dataset and write it in the tidy Parquet format")(_cmd_synth)


def _cmd_validate(args) -> int:
    from .synthetic.validate import validation_report

    if args.data:
        from .tidy import TidyDataset

        trials = TidyDataset(args.data).load()
    else:
        trials = _dataset_from(args)[0].load()
    ref = Path(args.reference) if args.reference else None
    if ref is not None and not ref.is_dir():
        print(f"reference {ref} not found: plotting generated data only", file=sys.stderr)
        ref = None
    path = validation_report(trials, args.out, ref)
    print(f"wrote {path} and per-mode PNGs to {args.out}")
    return 0


def _validate_opts(p):
    p.add_argument("--out", required=True, help="report folder")
    p.add_argument("--reference", default="../shared/data", help="shared data folder (normative/, real/)")
    p.add_argument("--data", default=None, help="validate this tidy folder instead of freshly generated data")
    _synth_options(p)


_cmd_validate.configure = _validate_opts
_register("validate", "plot/tabulate generated data against normative curves and real recordings")(_cmd_validate)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="gaitexp-data", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in _COMMANDS.values():
        add(sub)
    args = parser.parse_args(argv)
    return int(args._run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
