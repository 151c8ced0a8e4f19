"""Synthetic gait generator, the embedded default dataset (``dataset=synthetic``)."""
from .dataset import SyntheticDataset

__all__ = ["SyntheticDataset"]
