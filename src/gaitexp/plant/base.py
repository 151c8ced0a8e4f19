"""Plant base class: open loop by default; a closed-loop plant simulates the device."""
from __future__ import annotations

import numpy as np


class Plant:
    """``closed_loop`` plants get ``simulate(block, controller, estimator, smoother)``: the
    job's test stream and the fold's *fitted* stages (the streaming twins are built from
    them); they return the columns to merge into the traces."""

    name = "base"
    closed_loop = False

    def check_controller(self, controller) -> None:
        """Raise a one-line ValueError before any work when ``controller`` cannot drive this plant."""

    def simulate(self, block: dict, controller, estimator, smoother, segmenter=None) -> dict[str, np.ndarray]:  # pragma: no cover
        raise NotImplementedError(f"plant {self.name!r} is open loop")
