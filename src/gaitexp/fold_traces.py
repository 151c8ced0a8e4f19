"""A job's per-sample columns assembled fold by fold, each allocated once at the job's length.

Every fold's block is copied into its slice of the job's columns and dropped before the next
fold runs, so the job holds its traces plus one fold's block, not every fold's block and then
their concatenation. A one-fold job keeps its block's arrays as they are. Label columns (and
object columns) are small or rare: they are kept per fold and joined at the end.
"""
from __future__ import annotations

import numpy as np

SKIPPED = ("resets", "trial_starts", "reset_lag_s", "reset_since_max_s")  # block keys that are stream indices or smoother inputs, not trace columns


class FoldColumns:
    """``add(block)`` once per fold in order, then ``columns(join_labels)``."""

    def __init__(self, n_samples: int, n_folds: int, label_columns: tuple[str, ...]):
        self.n_samples, self.n_folds, self.label_columns = int(n_samples), int(n_folds), label_columns
        self.order: list[str] = []
        self.filled: dict[str, np.ndarray] = {}
        self.parts: dict[str, list] = {}
        self.at = 0

    def add(self, block: dict) -> None:
        """Move the fold's columns into the job's (the block is emptied)."""
        n = len(block["time_s"])
        if self.at + n > self.n_samples:
            raise ValueError(f"fold blocks hold more than the job's {self.n_samples} samples")
        if not self.order:
            self.order = [k for k in block if k not in SKIPPED]
        for key in self.order:
            v = block.pop(key)  # KeyError if a fold lacks a column the first fold has (as np.concatenate of them would)
            if self.n_folds == 1 or key in self.label_columns or not isinstance(v, np.ndarray) or v.dtype == object:
                self.parts.setdefault(key, []).append(v)
                continue
            self.filled[key] = dest = self._destination(key, v.dtype)
            dest[self.at : self.at + n] = v
        block.clear()
        self.at += n

    def _destination(self, key: str, dtype) -> np.ndarray:
        dest = self.filled.get(key)
        if dest is None:
            return np.empty(self.n_samples, dtype=dtype)
        wider = np.result_type(dest.dtype, dtype)
        return dest if wider == dest.dtype else dest.astype(wider)  # as np.concatenate would promote

    def columns(self, join_labels) -> dict:
        """Column name -> the job's array (label columns through ``join_labels(parts)``)."""
        if self.at != self.n_samples:
            raise ValueError(f"fold blocks hold {self.at} samples, the job {self.n_samples}")
        out = {}
        for key in self.order:
            if key in self.filled:
                out[key] = self.filled.pop(key)
                continue
            parts = self.parts.pop(key)
            out[key] = join_labels(parts) if key in self.label_columns else parts[0] if len(parts) == 1 else np.concatenate(parts)
        return out
