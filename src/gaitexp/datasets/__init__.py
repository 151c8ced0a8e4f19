"""Datasets: each produces a list of Trials (see gaitexp.trials.trial)."""
from .base import Dataset
from .camargo2021 import Camargo2021Dataset
from .synthetic import SyntheticDataset
from .tidy import TidyDataset

__all__ = ["Dataset", "SyntheticDataset", "TidyDataset", "Camargo2021Dataset"]
