"""Declarative paper pipelines: sweeps of jobs, a job cache, and the tables/figures they write.

See ``docs/pipelines.md``; entry point ``gaitexp-pipeline`` (:mod:`gaitexp.pipeline_cli`).
"""
from .spec import JobSpec, PipelineError, PipelineSpec, find_spec, load_spec

__all__ = ["PipelineSpec", "JobSpec", "PipelineError", "load_spec", "find_spec"]
