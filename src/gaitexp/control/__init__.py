"""Phase-based control: virtual constraints and the PD impedance law."""
from .virtual_constraints import VirtualConstraints

__all__ = ["VirtualConstraints"]
