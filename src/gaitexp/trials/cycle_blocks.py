"""Batch engine: run a per-sample recursion for all cycles at once.

A recursion that restarts at every heel strike (stage switching, the Kalman smoother) is
sequential inside a cycle but independent across cycles. ``CycleBlocks`` lays the samples
out as (n_cycles, max_len) blocks so the recursion loops over the within-cycle index and
is vectorised over cycles; the streaming path runs the same maths one sample at a time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def segment_starts(n: int, reset_idx: np.ndarray) -> np.ndarray:
    """Start indices of the segments between resets; sample 0 always starts one."""
    r = np.asarray(reset_idx, dtype=np.int64)
    r = r[(r > 0) & (r < n)]
    return np.unique(np.concatenate([[0], r]))


@dataclass
class Block:
    """Cycles of similar length: ``index`` (n_cyc, L) into the samples, ``mask`` valid entries."""

    index: np.ndarray
    mask: np.ndarray
    segments: np.ndarray  # segment numbers of the rows

    def gather(self, values: np.ndarray, fill: float = np.nan) -> np.ndarray:
        out = values[np.where(self.mask, self.index, 0)].astype(float)
        out[~self.mask] = fill
        return out

    def scatter(self, out: np.ndarray, values: np.ndarray) -> None:
        out[self.index[self.mask]] = values[self.mask]


def cycle_blocks(n: int, reset_idx: np.ndarray, max_waste: float = 2.0) -> list[Block]:
    """Group segments by length into blocks whose padding stays below ``max_waste`` x samples."""
    starts = segment_starts(n, reset_idx)
    ends = np.append(starts[1:], n)
    lengths = ends - starts
    order = np.argsort(lengths, kind="stable")
    blocks = []
    i = 0
    while i < len(order):
        j = i + 1
        total = lengths[order[i]]
        # grow the block while padding to the longest stays cheap
        while j < len(order):
            longest = lengths[order[j]]
            if longest * (j - i + 1) > max_waste * (total + longest):
                break
            total += longest
            j += 1
        rows = order[i:j]
        L = int(lengths[rows].max())
        offs = np.arange(L)
        index = starts[rows, None] + offs[None, :]
        mask = offs[None, :] < lengths[rows, None]
        blocks.append(Block(index=index, mask=mask, segments=rows))
        i = j
    return blocks


def segment_id(n: int, reset_idx: np.ndarray) -> np.ndarray:
    """Per-sample segment number (0 before the first reset after sample 0)."""
    starts = segment_starts(n, reset_idx)
    seg = np.zeros(n, dtype=np.int64)
    seg[starts[1:]] = 1
    return np.cumsum(seg)
