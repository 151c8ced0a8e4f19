"""`plant=none`: open-loop evaluation; the 'actual' joint angles are the recorded ones."""
from __future__ import annotations

from dataclasses import dataclass

from ..schemas import schema
from .base import Plant


class NoPlant(Plant):
    name = "none"


@schema("plant", "none")
@dataclass
class NoPlantConf:
    _target_: str = "gaitexp.plant.none.NoPlant"
