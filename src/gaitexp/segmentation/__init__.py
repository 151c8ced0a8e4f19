"""Segmentation: the heel strikes the estimator and smoother reset on (detected, as on a device)."""
from .base import Segmenter
from .events import EventSegmenter
from .foot_acc import FootAccSegmenter
from .thigh import ThighSegmenter

__all__ = ["Segmenter", "EventSegmenter", "FootAccSegmenter", "ThighSegmenter"]
