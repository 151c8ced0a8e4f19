"""A finished job's freed heap goes back to the OS (what keeps loky's leak guard from
replacing a worker between real-data jobs)."""
from __future__ import annotations

import subprocess
import sys

import pytest

SCRIPT = """
import numpy as np, psutil
from gaitexp.tracking.freed_memory import release_freed_memory
rss = lambda: psutil.Process().memory_info().rss
big = np.ones(2_000_000); del big  # glibc raises its mmap threshold: 1 MB arrays now come from the heap
arrays, pinned = [], []
for _ in range(100):
    arrays.append(np.ones(125_000)); pinned.append(np.ones(10))
top = arrays[-1]  # the heap's top stays in use: free() alone cannot shrink the heap
del arrays
freed = rss()
print(release_freed_memory(), freed - rss())
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc_trim")
def test_freed_heap_goes_back_to_the_os():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "True"
    assert int(out[1]) > 60e6, f"only {int(out[1]) / 1e6:.0f} MB of ~100 MB freed went back"
