"""``hydra/sweeper=job_list``: Hydra's basic sweeper over an explicit list of jobs.

Hydra's basic sweeper launches the cartesian product of its ``key=a,b`` axes. A pipeline's
jobs are a list of override sets that a product cannot express (``+experiment=best`` next to
``estimator=time_based smoother=kalman_adaptive``); run as one multirun per set, the sets
queue one behind the other and a one-job set leaves the other workers idle. This sweeper
reads the jobs from a YAML file (``hydra.sweeper.jobs_file``: a list of override lists),
puts the multirun's own command-line overrides (not sweeps) in front of each (a job's own
override of the same key comes last, so it wins), and hands them all
to the launcher in one batch (or ``max_batch_size`` chunks), so a joblib pool runs every job
of a pipeline side by side::

    gaitexp -m hydra/sweeper=job_list hydra.sweeper.jobs_file=jobs.yaml hydra/launcher=joblib

Each job is composed once up front in the driver only for the first job of a batch (as
``quick_check``; ``gaitexp-pipeline`` composes every job before it starts anything) and once
in the worker that runs it.
"""
from dataclasses import dataclass
from typing import List, Optional

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore

from .compose_memo import memoised
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException


@dataclass
class JobListSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.job_list.JobListSweeper"
    jobs_file: Optional[str] = None


ConfigStore.instance().store(group="hydra/sweeper", name="job_list", node=JobListSweeperConf, provider="gaitexp")


class JobListSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int], params: Optional[dict] = None, jobs_file: Optional[str] = None) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)
        self.jobs_file = jobs_file

    def setup(self, *, hydra_context, task_function, config) -> None:
        super().setup(hydra_context=memoised(hydra_context), task_function=task_function, config=config)

    def split_arguments(self, overrides: List[Override], max_batch_size: Optional[int]) -> List[List[List[str]]]:
        """The command-line overrides + every listed job's own (last: they win), in ``max_batch_size`` chunks."""
        common = []
        for o in overrides:
            if o.is_sweep_override():
                raise HydraException(f"hydra/sweeper=job_list: {o.input_line}: a sweep; list the jobs in the jobs file")
            common.append(f"{o.get_key_element()}={o.get_value_element_as_str()}")
        from gaitexp.tracking.sweep_expansion import read_jobs  # gaitexp only once a sweep uses this sweeper

        jobs = [common + list(j) for j in read_jobs(self.jobs_file)]
        if max_batch_size is None:
            return [jobs]
        return list(BasicSweeper.split_overrides_to_chunks(jobs, max_batch_size))

    def validate_batch_is_legal(self, batch) -> None:
        super().validate_batch_is_legal(batch[:1])
