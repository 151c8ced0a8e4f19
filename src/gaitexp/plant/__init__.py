"""Plants: what the controller drives (``none`` = open loop, the recorded joint angles)."""
from .base import Plant
from .none import NoPlant
from .prosthesis import ProsthesisPlant

__all__ = ["Plant", "NoPlant", "ProsthesisPlant"]
