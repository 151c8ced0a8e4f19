"""Synthetic gait generator, the embedded default dataset (``dataset=synthetic``)."""
from .dataset import SyntheticConf, SyntheticDataset

__all__ = ["SyntheticDataset", "SyntheticConf"]
