"""Hydra plugins shipped with gaitexp: ``hydra/sweeper=parallel_check``, ``quick_check`` and
``job_list``.

All three subclass Hydra's own basic sweeper, which Hydra ships only as
``hydra._internal.core_plugins.basic_sweeper.BasicSweeper`` (``hydra-core`` is pinned to 1.3.x
for it): its override expansion, batching and launch are Hydra's, not written again here."""
