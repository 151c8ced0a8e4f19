"""Segment mass, centre of mass and inertia scaled from body mass and height.

Fractions from Winter DA (2009) *Biomechanics and Motor Control of Human Movement*, 4th ed.,
Wiley, Table 4.1 (segment mass / total body mass, centre of mass / segment length and
radius of gyration / segment length, after Dempster WT (1955) *Space requirements of the
seated operator*, WADC-TR-55-159), and segment lengths as fractions of body height from
Winter's Fig. 4.1 (after Drillis R, Contini R (1966) *Body segment parameters*, Rep.
1166-03, NYU School of Engineering and Science).

Rows used (Winter Table 4.1)
    foot and leg  femoral condyles / medial malleolus: mass 0.061, COM 0.606 from knee,
                  radius of gyration about the proximal end 0.735 (x leg length)
    foot          lateral malleolus / head of metatarsal II: mass 0.0145, COM 0.50,
                  radius of gyration about the proximal end 0.690 (x foot segment length)
Lengths (Winter Fig. 4.1): knee height 0.285 H, ankle height 0.039 H (leg = 0.246 H),
foot length 0.152 H. The malleolus-to-metatarsal-head segment is taken as
``FOOT_SEGMENT_OF_FOOT_LENGTH`` = 0.6 of the foot length (our assumption: heel ~0.2 and
toes ~0.2 of the foot lie outside it).

A powered prosthesis is lighter than the limb it replaces (~3-5 kg knee + ankle); the
``mass_scale`` factor of the plant scales these anatomical values when wanted.
"""
from __future__ import annotations

from dataclasses import dataclass

G_MPS2 = 9.81

LEG_MASS_FRAC = 0.061  # foot and leg
LEG_COM_FRAC = 0.606
LEG_GYR_PROX_FRAC = 0.735
FOOT_MASS_FRAC = 0.0145
FOOT_COM_FRAC = 0.50
FOOT_GYR_PROX_FRAC = 0.690
LEG_LENGTH_OF_HEIGHT = 0.285 - 0.039
FOOT_LENGTH_OF_HEIGHT = 0.152
FOOT_SEGMENT_OF_FOOT_LENGTH = 0.6


@dataclass(frozen=True)
class Segment:
    """A rigid segment rotating about its proximal joint."""

    mass_kg: float
    com_m: float  # distance joint -> centre of mass
    inertia_kgm2: float  # about the joint axis

    @property
    def gravity_nm(self) -> float:
        """m g d: the gravity torque amplitude about the joint."""
        return self.mass_kg * G_MPS2 * self.com_m


def shank_foot(body_mass_kg: float, height_m: float, mass_scale: float = 1.0) -> Segment:
    """Shank + foot as one body about the knee (Winter Table 4.1, 'foot and leg')."""
    length = LEG_LENGTH_OF_HEIGHT * height_m
    m = mass_scale * LEG_MASS_FRAC * body_mass_kg
    return Segment(m, LEG_COM_FRAC * length, m * (LEG_GYR_PROX_FRAC * length) ** 2)


def foot(body_mass_kg: float, height_m: float, mass_scale: float = 1.0) -> Segment:
    """Foot about the ankle (Winter Table 4.1, 'foot')."""
    length = FOOT_SEGMENT_OF_FOOT_LENGTH * FOOT_LENGTH_OF_HEIGHT * height_m
    m = mass_scale * FOOT_MASS_FRAC * body_mass_kg
    return Segment(m, FOOT_COM_FRAC * length, m * (FOOT_GYR_PROX_FRAC * length) ** 2)
