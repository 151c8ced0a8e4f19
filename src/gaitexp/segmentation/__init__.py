"""Segmentation: the heel strikes the estimator and smoother reset on (detected, as on a device)."""
from .base import Segmenter
from .events import EventSegmenter

__all__ = ["Segmenter", "EventSegmenter"]
