"""docs/adding_an_estimator.md, followed literally: its code blocks run in order.

The toy estimator there reads ``knee_deg`` (not the thigh): the engine (``gaitexp.evaluate``)
and ``PhaseTracker`` feed it without any change to ``job.py`` or ``streaming.py``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[1] / "docs" / "adding_an_estimator.md"


def test_the_page_runs_as_written():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 3
    ns: dict = {"__name__": "adding_an_estimator"}
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), ns)  # noqa: S102 - the page is the test
    pooled = ns["pooled"].set_index("signal")["value"]
    assert {"s_hat", "s_tilde"} <= set(pooled.index)
    assert 0 < pooled["s_tilde"] < 25  # a knee-excursion phase is far better than chance (~29 %)
    assert ns["result"].summary["n_folds"] == 3
    assert np.isfinite(ns["streamed"]).all()
