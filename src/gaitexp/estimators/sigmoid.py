"""The biased sigmoid of paper Eq. (model), its least-squares fit (Eq. fitting) and inverse (Eq. estimate).

    phi = f(s) = h / (1 + exp(-k (s - s0))) + b          (h > 0; k > 0 rising, k < 0 falling)
    s   = f^-1(phi) = s0 - ln(h / (phi - b) - 1) / k,    phi in (b, b + h)
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

#: the inverse clips phi into [b + EPS h, b + h - EPS h] so no NaN or inf can appear
INVERSE_EPS = 1e-4


@dataclass(frozen=True)
class Sigmoid:
    h: float
    k: float
    s0: float
    b: float

    def __call__(self, s):
        return self.h / (1.0 + np.exp(-self.k * (np.asarray(s, dtype=float) - self.s0))) + self.b

    def inverse(self, phi_deg):
        """Vectorised inverse; inputs outside the open range are clipped into it."""
        lo = self.b + INVERSE_EPS * self.h
        hi = self.b + self.h - INVERSE_EPS * self.h
        phi = np.clip(np.asarray(phi_deg, dtype=float), lo, hi)
        return self.s0 - np.log(self.h / (phi - self.b) - 1.0) / self.k

    def inverse_scalar(self, phi_deg: float) -> float:
        """Same maths as ``inverse`` for one float (streaming path)."""
        lo = self.b + INVERSE_EPS * self.h
        hi = self.b + self.h - INVERSE_EPS * self.h
        phi = lo if phi_deg < lo else hi if phi_deg > hi else phi_deg
        return self.s0 - math.log(self.h / (phi - self.b) - 1.0) / self.k


#: fits already made in this process, by their exact inputs (see :func:`fit_sigmoid`)
_FITS: dict[bytes, Sigmoid] = {}
_MAX_FITS = 4096
FIT_COUNTS = {"computed": 0, "reused": 0}


def fit_sigmoid(s: np.ndarray, phi_deg: np.ndarray, rising: bool) -> Sigmoid:
    """Least-squares fit of one stage's sigmoid to (s, phi) samples (scipy ``least_squares``).

    ``rising`` fixes the sign of k (swing rises; stance and retraction fall), so the fitted
    stage is monotonic in the direction the thigh moves.

    The fit is a deterministic function of its inputs, so a fit of exactly the same samples
    (same bytes) is made once per process and reused: the fused smoother refits its
    estimator's stages, and the jobs of a sweep that share a worker fit the same training
    folds (``FIT_COUNTS`` counts both; each job's ``gaitexp_job.json`` records its share).
    """
    s = np.ascontiguousarray(s, dtype=float)
    phi = np.ascontiguousarray(phi_deg, dtype=float)
    if len(s) < 4:
        raise ValueError(f"sigmoid fit needs >= 4 samples, got {len(s)}")
    if len(phi) != len(s):
        raise ValueError(f"sigmoid fit needs as many phi as s samples, got {len(phi)} and {len(s)}")
    key = hashlib.blake2b(s.tobytes() + phi.tobytes() + (b"+" if rising else b"-"), digest_size=16).digest()
    known = _FITS.get(key)
    if known is not None:
        FIT_COUNTS["reused"] += 1
        return known
    fitted = _least_squares_sigmoid(s, phi, rising)
    if len(_FITS) >= _MAX_FITS:
        _FITS.pop(next(iter(_FITS)))  # oldest first
    _FITS[key] = fitted
    FIT_COUNTS["computed"] += 1
    return fitted


def _least_squares_sigmoid(s: np.ndarray, phi: np.ndarray, rising: bool) -> Sigmoid:
    span = max(float(s[-1] - s[0]), 1e-3)
    rng = max(float(phi.max() - phi.min()), 1e-3)
    sign = 1.0 if rising else -1.0
    k0 = sign * 8.0 / span
    x0 = np.array([rng * 1.2, k0, 0.5 * (s[0] + s[-1]), float(phi.min()) - 0.1 * rng])
    k_lo, k_hi = (1e-3, 1e3) if rising else (-1e3, -1e-3)
    lower = [1e-3, k_lo, s[0] - 2 * span, phi.min() - 10 * rng]
    upper = [100 * rng, k_hi, s[-1] + 2 * span, phi.max() + 10 * rng]

    def residual(p):
        h, k, s0, b = p
        return h / (1.0 + np.exp(-k * (s - s0))) + b - phi

    res = least_squares(residual, x0, bounds=(lower, upper), method="trf", x_scale="jac")
    h, k, s0, b = (float(v) for v in res.x)
    return Sigmoid(h=h, k=k, s0=s0, b=b)
