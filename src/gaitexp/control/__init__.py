"""Phase-based control: virtual constraints and the PD impedance law."""
from .pd import VirtualConstraintPD
from .virtual_constraints import VirtualConstraints

__all__ = ["VirtualConstraints", "VirtualConstraintPD"]
