"""Label columns of the traces as categoricals of their str values (integer codes, one str per
label, not one object per sample), built from codes wherever the labels already have them."""
from __future__ import annotations

import numpy as np
import pandas as pd

LABEL_COLUMNS = ("subject", "trial", "mode", "side", "fold")  # the traces' label columns


def run_starts(values) -> np.ndarray:
    """Index of the first sample of every run of equal values (per-sample labels come in runs:
    one trial, one cycle, one mode), so a label pass can look at one sample per run."""
    values = np.asarray(values)
    if len(values) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(np.r_[True, values[1:] != values[:-1]])


def label_column(values: np.ndarray) -> pd.Categorical:
    """Labels as a categorical of their str values (1-2 B/sample instead of one str per sample).

    Traces hold labels in runs (one trial, one cycle), so only the first sample of each run is
    hashed (same codes and order as ``pd.factorize`` of every sample)."""
    if isinstance(values, pd.Categorical) and all(isinstance(c, str) for c in values.categories):
        return values  # already str labels (concat_block's per-trial columns)
    values = np.asarray(values)
    if len(values) > 1:
        heads = run_starts(values)
        head_codes, uniq = pd.factorize(values[heads], use_na_sentinel=False)
        codes = np.repeat(head_codes, np.diff(np.r_[heads, len(values)]))
    else:
        codes, uniq = pd.factorize(values, use_na_sentinel=False)
    names = [str(u) for u in uniq]
    if len(set(names)) < len(names):  # distinct values with equal str (1 and "1"): merge them
        codes, names = pd.factorize(np.array(names, dtype=object)[codes])
        names = list(names)
    return pd.Categorical.from_codes(codes, dtype=pd.CategoricalDtype(pd.Index(names, dtype=object)))


def code_dtype(n_categories: int) -> type:
    """The integer type pandas keeps a categorical's codes in (no cast when it is built)."""
    return np.int8 if n_categories < 127 else np.int16 if n_categories < 32767 else np.int32


def categorical_by_appearance(codes: np.ndarray, names: list) -> pd.Categorical:
    """``names[codes]`` as a categorical of str values, exactly as :func:`label_column` makes it
    from the per-sample values: categories in order of first appearance, unused names
    dropped, names with equal str merged; only the runs' first samples are looked at."""
    codes = np.asarray(codes)
    strs = [str(x) for x in names]
    order: dict[str, int] = {}
    remap = np.zeros(max(len(names), 1), dtype=np.int64)
    for c in pd.unique(codes[run_starts(codes)]):
        remap[c] = order.setdefault(strs[c], len(order))
    small = remap.astype(code_dtype(len(order)))
    return pd.Categorical.from_codes(small[codes], dtype=pd.CategoricalDtype(pd.Index(list(order), dtype=object)))


def concat_labels(parts: list) -> pd.Categorical:
    """The folds' label columns as one categorical (categories in order of first appearance,
    as :func:`label_column` of the concatenated values would give them)."""
    parts = [label_column(p) for p in parts]
    if len(parts) == 1:
        return parts[0]
    names = pd.Index(list(dict.fromkeys(c for p in parts for c in p.categories)), dtype=object)
    codes = np.concatenate([np.where(p.codes >= 0, names.get_indexer(p.categories)[p.codes], -1) for p in parts])
    return pd.Categorical.from_codes(codes, dtype=pd.CategoricalDtype(names))


def constant_labels(value: str, n: int) -> pd.Categorical:
    """``n`` samples of one label (the fold's name, the global model key): 1 B per sample."""
    return pd.Categorical.from_codes(np.zeros(n, dtype=np.int8), dtype=pd.CategoricalDtype(pd.Index([value], dtype=object)))
