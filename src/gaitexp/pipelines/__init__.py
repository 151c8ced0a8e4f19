"""Declarative paper pipelines: named sets of jobs (run by the one engine) and the tables/figures
built from their results. See ``docs/pipelines.md``; entry point ``gaitexp-pipeline``.
"""
from .spec import JobSet, PipelineError, PipelineSpec, find_spec, load_spec

__all__ = ["PipelineSpec", "JobSet", "PipelineError", "load_spec", "find_spec"]
