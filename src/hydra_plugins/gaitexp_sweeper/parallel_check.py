"""``hydra/sweeper=parallel_check``: Hydra's basic sweeper, with its up-front check of every job
of a batch run on the joblib launcher's workers instead of one after another in the driver,
and a batch whose jobs are all FINISHED in the store answered from the store.

Hydra's basic sweeper composes every job of a batch before launching any
(``validate_batch_is_legal``), serially in the driver while the workers have not started: one
compose of gaitexp's config is ~0.14 s, so 200 jobs wait ~30 s before the first one runs. This
sweeper checks the same jobs the same way (``load_sweep_config`` of each one, the call Hydra's
check and its joblib launcher make) on the loky workers the launcher then reuses for the jobs,
split in chunks so that each chunk ships Hydra's state once. The first job (in launch order)
that cannot be composed is composed again in the driver, so the sweep stops before anything
runs with the error Hydra's basic sweeper raises for it.
The workers start (and import the job stack) in a thread of the driver when the multirun
starts (``start_workers_early``, called by gaitexp's sweep callback before Hydra instantiates
the sweeper), while the driver opens the MLflow store and creates the sweep's parent run.
With another launcher (basic, Ray, submitit) or one worker, the check is the basic sweeper's,
in the driver; with Hydra's basic launcher the configs it composes are the ones the launcher
then runs (``composed_once``: one compose per job instead of two). Every process composes each distinct
selection of group entries once (``compose_memo``); with the joblib launcher the configs the
check composed are handed to the workers that run the jobs through a temporary folder.

Where the check composes a job it also knows the job's identity: when the store holds every
job of a batch FINISHED (``tracking.resume``, the default), nothing is launched; each job's
``skipped`` record is written to its folder, as the job would have written it
(``gaitexp.tracking.finished_jobs``). The look-ups stop at the first job not found, so a new
sweep pays one.
"""
import shutil
import tempfile
import threading
from dataclasses import dataclass
from typing import Any, List, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore
from hydra.core.utils import JobReturn, JobStatus
from hydra.types import HydraContext
from omegaconf import OmegaConf

from .compose_memo import memoised
from .composed_once import ComposedOnce

CHUNKS_PER_WORKER = 4  # load balance against Hydra's state shipped once per chunk (~10 ms)


@dataclass
class ParallelCheckSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.parallel_check.ParallelCheckSweeper"


ConfigStore.instance().store(group="hydra/sweeper", name="parallel_check", node=ParallelCheckSweeperConf, provider="gaitexp")


def store_answer(sweep_config, job_num: int, looking: bool) -> Optional[dict]:
    """The job's ``skipped`` record when ``looking`` and the store has it FINISHED, else None."""
    if not looking:
        return None
    from gaitexp.tracking.finished_jobs import finished_record

    return finished_record(sweep_config, job_num)


def first_uncomposable(state, hydra_context, config, jobs: List[List[str]], numbers: List[int], tracking: bool,
                       first_num: int = 0, look_up: Any = False) -> tuple:  # fmt: skip
    """In a launcher worker: Hydra's state as the launcher sets it, the job stack imported (the
    worker's memory reference for loky's leak guard, as for the jobs that follow), then each job
    composed as Hydra's check composes it. Returns (the number of the first that fails or None,
    the ``skipped`` records of the jobs the store has FINISHED, whether the look-ups met a job
    the store does not have): with ``look_up``, looked up until the first job not found; with
    ``look_up="writer"`` nothing is looked up here: each job's ``identity_item`` (or None) is
    returned instead, for the sweep's store writer (the worker never opens the store)."""
    from hydra.core.singleton import Singleton

    from gaitexp.engine.launcher_pool import import_job_stack

    Singleton.set_state(state)
    import_job_stack(tracking)
    answers, looking, memo = [], look_up is True, {}
    for number, overrides in zip(numbers, jobs):
        try:
            cfg = hydra_context.config_loader.load_sweep_config(master_config=config, sweep_overrides=list(overrides))
        except Exception:
            return number, answers, True
        if look_up == "writer":
            from gaitexp.tracking.finished_jobs import identity_item

            answers.append(identity_item(cfg, first_num + number, memo))
            continue
        rec = store_answer(cfg, first_num + number, looking)
        looking = looking and rec is not None
        if rec is not None:
            answers.append(rec)
    return None, answers, look_up is True and not looking


def store_writer(config):
    """The multirun's MLflow writer process (gaitexp's basic-launcher sweeps), or None."""
    from gaitexp.tracking.writer_client import active

    return active(OmegaConf.select(config, "hydra.sweep.dir", default=None))


def joblib_workers(config) -> int:
    from gaitexp.tracking.early_workers import joblib_workers as workers  # gaitexp only once a sweep uses this sweeper

    return workers(config)


def basic_launcher(config) -> bool:
    return str(OmegaConf.select(config, "hydra.launcher._target_", default="")).endswith("core_plugins.basic_launcher.BasicLauncher")


def resumable(config) -> bool:
    """Whether jobs of this multirun skip what the store has FINISHED (``tracking.resume``)."""
    return bool(OmegaConf.select(config, "tracking.enabled", default=True)) and bool(
        OmegaConf.select(config, "tracking.resume", default=True)
    )




class StoreAnsweredLauncher:
    """The sweep's launcher, except for a batch the check found FINISHED in the store: its
    jobs' records are written and it returns without launching anything."""

    def __init__(self, launcher, sweeper: "ParallelCheckSweeper") -> None:
        self.launcher, self.sweeper = launcher, sweeper

    def __getattr__(self, name: str) -> Any:
        return getattr(self.launcher, name)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        answers, self.sweeper.answers = self.sweeper.answers, None
        self.sweeper.next_job_num = initial_job_idx + len(job_overrides)
        if answers is None or len(answers) != len(job_overrides):
            return self.launcher.launch(job_overrides, initial_job_idx=initial_job_idx)
        from gaitexp.tracking.finished_jobs import pooled_value, write_answers

        loader = self.sweeper.hydra_context.config_loader
        if isinstance(loader, ComposedOnce):
            loader.kept.clear()  # the configs kept for jobs that are not launched
        answers = sorted(answers, key=lambda r: r["job_num"])
        write_answers(answers)
        return [
            JobReturn(overrides=list(ov), working_dir=rec["output_dir"], status=JobStatus.COMPLETED, _return_value=pooled_value(rec))
            for ov, rec in zip(job_overrides, answers)
        ]  # fmt: skip


class ParallelCheckSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int], params: Optional[dict] = None) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)
        self.answers: Optional[List[dict]] = None  # the checked batch's store answers, when all FINISHED
        self.next_job_num = 0
        self.starting: Optional[threading.Thread] = None
        self.share_dir: Optional[str] = None

    def sweep(self, arguments: List[str]) -> Any:
        try:
            return super().sweep(arguments)
        finally:
            if self.share_dir:
                shutil.rmtree(self.share_dir, ignore_errors=True)

    def setup(self, *, hydra_context: HydraContext, task_function, config) -> None:
        if joblib_workers(config) >= 2:  # the config a worker's check composed, loaded by the worker that runs the job
            self.share_dir = tempfile.mkdtemp(prefix="gaitexp_composed_")
        hydra_context = memoised(hydra_context, self.share_dir)  # one compose per group selection, in every process
        if basic_launcher(config):  # the check's configs are the launcher's (same process)
            hydra_context = HydraContext(config_loader=ComposedOnce(hydra_context.config_loader), callbacks=hydra_context.callbacks)
        super().setup(hydra_context=hydra_context, task_function=task_function, config=config)
        self.launcher = StoreAnsweredLauncher(self.launcher, self)
        from gaitexp.tracking.early_workers import start_workers, take_early_start

        early = take_early_start(config)
        self.starting = start_workers(config, inline_tracking=store_writer(config) is None) if early is False else early

    def join_workers(self) -> None:
        if self.starting is not None:
            self.starting.join()
            self.starting = None

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        self.answers = None
        self.join_workers()
        workers = min(joblib_workers(self.config), len(batch))
        if workers < 2:
            return self.check_here(batch)
        from hydra.core.singleton import Singleton
        from joblib import delayed

        from gaitexp.engine.launcher_pool import launcher_pool

        n_chunks = min(len(batch), workers * CHUNKS_PER_WORKER)
        numbers = [list(range(i, len(batch), n_chunks)) for i in range(n_chunks)]
        writer = store_writer(self.config)  # the workers' runs and look-ups go to it: no MLflow in them
        tracking = writer is None and bool(OmegaConf.select(self.config, "tracking.enabled", default=True))
        look_up, state = resumable(self.config), Singleton.get_state()
        if look_up and writer is not None:
            look_up = "writer"
        results = launcher_pool(workers)(
            delayed(first_uncomposable)(state, self.hydra_context, self.config, [batch[k] for k in ks], ks, tracking,
                                        self.next_job_num, look_up)
            for ks in numbers
        )  # fmt: skip
        failed = [k for k, _, _ in results if k is not None]
        if failed:  # the first failing job, composed here: Hydra's own error, as the basic sweeper raises it
            super().validate_batch_is_legal([batch[min(failed)]])
        if look_up == "writer":  # one request for the batch; the answers shared with the jobs
            from gaitexp.tracking.finished_jobs import answers_of

            self.answers = answers_of(writer, [item for _, items, _ in results for item in items])
            writer.share_answers()
        elif look_up and not any(missing for _, _, missing in results):
            self.answers = [rec for _, answers, _ in results for rec in answers]

    def check_here(self, batch: Sequence[Sequence[str]]) -> None:
        """Hydra's basic check (every job composed in this process, its error raised as is),
        with the store look-ups; the configs kept for the basic launcher."""
        loader = self.hydra_context.config_loader
        looking, answers, composed = resumable(self.config), [], []
        writer = store_writer(self.config) if looking else None
        for i, overrides in enumerate(batch):
            if isinstance(loader, ComposedOnce):
                cfg = loader.compose_for_launch(self.config, list(overrides))
            else:
                cfg = loader.load_sweep_config(self.config, list(overrides))
            if writer is not None:  # every job composed first: the writer opens the store meanwhile
                composed.append(cfg)
                continue
            rec = store_answer(cfg, self.next_job_num + i, looking)
            looking = looking and rec is not None
            if rec is not None:
                answers.append(rec)
        if writer is not None:  # all look-ups in one request; the launched jobs take theirs
            from gaitexp.tracking.finished_jobs import writer_answers

            self.answers = writer_answers(composed, self.next_job_num, writer)
            writer.share_answers()  # a joblib sweep's jobs (one worker) take theirs from the spool
        elif looking:
            self.answers = answers
