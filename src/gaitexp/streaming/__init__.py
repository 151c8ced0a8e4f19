"""Streaming API: one sample in, phase out, in O(1) time and memory (see docs/streaming.md)."""
from .phase_tracker import PhaseSample, PhaseTracker
from .phase_wrap import PhaseWrap

__all__ = ["PhaseSample", "PhaseTracker", "PhaseWrap"]
