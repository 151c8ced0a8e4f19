"""Audit an MLflow store after sweeps: lost, duplicated, failed job runs, per config hash.

``python -m gaitexp.tracking.audit --uri sqlite:///outputs/mlflow.db --experiment gaitexp``
prints one line per status and the duplicate / unfinished config hashes. Used by the sweep
tests and ``benchmarks/sweep_scale.py`` through ``audit_store``.
"""
from __future__ import annotations

import argparse
import json
from collections import Counter
from dataclasses import asdict, dataclass, field

from .config_hash import HASH_TAG


@dataclass
class StoreAudit:
    experiment: str
    job_runs: int = 0
    sweeps: int = 0
    by_status: dict[str, int] = field(default_factory=dict)
    finished_hashes: int = 0  # distinct config hashes with a FINISHED run
    duplicated_hashes: list[str] = field(default_factory=list)  # > 1 FINISHED run
    unfinished_hashes: list[str] = field(default_factory=list)  # runs, but none FINISHED

    @property
    def duplicates(self) -> int:
        return len(self.duplicated_hashes)


def job_runs(uri: str, experiment: str) -> list:
    """Every job run (not sweep parents) of the experiment, all pages."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        return []
    out, token = [], None
    while True:
        page = client.search_runs([exp.experiment_id], max_results=1000, page_token=token)
        out.extend(page)
        token = page.token
        if not token:
            return out


def audit_store(uri: str, experiment: str) -> StoreAudit:
    runs = job_runs(uri, experiment)
    jobs = [r for r in runs if r.data.tags.get("gaitexp.kind") != "sweep"]
    audit = StoreAudit(experiment=experiment, job_runs=len(jobs), sweeps=len(runs) - len(jobs))
    audit.by_status = dict(Counter(r.info.status for r in jobs))
    finished = Counter(r.data.tags.get(HASH_TAG) for r in jobs if r.info.status == "FINISHED")
    any_run = {r.data.tags.get(HASH_TAG) for r in jobs}
    audit.finished_hashes = len(finished)
    audit.duplicated_hashes = sorted(h for h, n in finished.items() if n > 1)
    audit.unfinished_hashes = sorted(h for h in any_run if h not in finished)
    return audit


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uri", default="sqlite:///outputs/mlflow.db")
    ap.add_argument("--experiment", default="gaitexp")
    args = ap.parse_args(argv)
    audit = audit_store(args.uri, args.experiment)
    print(json.dumps({**asdict(audit), "duplicates": audit.duplicates}, indent=2))
    return 1 if audit.duplicates or audit.unfinished_hashes else 0


if __name__ == "__main__":
    raise SystemExit(main())
