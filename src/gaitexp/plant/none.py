"""`plant=none`: open-loop evaluation; the 'actual' joint angles are the recorded ones."""
from __future__ import annotations

from ..schemas import stage
from .base import Plant


@stage("plant", "none")
class NoPlant(Plant):
    name = "none"
