"""Datasets: each produces a list of Trials (see gaitexp.trial)."""
from .base import Dataset

__all__ = ["Dataset"]
