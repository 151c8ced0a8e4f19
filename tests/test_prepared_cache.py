"""Prepared-data cache: a hit equals a fresh computation; a changed file, config or code version misses."""
import os
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from gaitexp.engine import prepared_cache
from gaitexp.entry.app import conf_dir
from gaitexp.datasets.cli import write_tidy
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.engine.job import run_job
from gaitexp.schemas import register_all


@pytest.fixture(scope="module")
def tidy_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("tidy")
    write_tidy(SyntheticDataset(n_subjects=2, strides_per_mode=4, modes=["LW", "SA"], seed=5).load(), root)
    return root


def job_cfg(tmp_path, root, *extra):
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "dataset=tidy", f"dataset.root={root}", "tracking=none", f"cache.dir={tmp_path / 'cache'}", *extra])
    GlobalHydra.instance().clear()
    return cfg


def fresh(monkeypatch):
    """Forget the in-process entries so a lookup goes to disk."""
    monkeypatch.setattr(prepared_cache, "_memory", {})
    prepared_cache.stats.update(hits=0, misses=0)


def test_hit_equals_no_cache_and_serves_other_stages(tmp_path, tidy_root, monkeypatch):
    fresh(monkeypatch)
    off = run_job(job_cfg(tmp_path, tidy_root, "cache.prepared=false"))
    assert prepared_cache.stats == {"hits": 0, "misses": 0}
    first = run_job(job_cfg(tmp_path, tidy_root))
    assert prepared_cache.stats == {"hits": 0, "misses": 2}  # trials + prepared stored
    fresh(monkeypatch)  # as in another worker process: read from disk
    second = run_job(job_cfg(tmp_path, tidy_root))
    assert prepared_cache.stats == {"hits": 2, "misses": 0}
    for r in (first, second):
        pd.testing.assert_frame_equal(r.metrics, off.metrics)
        pd.testing.assert_frame_equal(r.traces, off.traces)
        assert r.summary == off.summary
    other = run_job(job_cfg(tmp_path, tidy_root, "smoother=kalman_adaptive"))  # another stage: still a hit
    assert prepared_cache.stats["misses"] == 0 and not other.metrics.equals(off.metrics)
    assert len([p for p in (tmp_path / "cache" / "prepared").iterdir() if p.is_dir()]) == 2


def test_changed_file_config_or_code_misses(tmp_path, tidy_root, monkeypatch):
    fresh(monkeypatch)
    run_job(job_cfg(tmp_path, tidy_root))
    assert prepared_cache.stats["misses"] == 2
    fresh(monkeypatch)
    run_job(job_cfg(tmp_path, tidy_root, "segmentation=thigh"))  # same trials, new segmentation
    assert prepared_cache.stats == {"hits": 1, "misses": 1}
    fresh(monkeypatch)
    run_job(job_cfg(tmp_path, tidy_root, "dataset.spike_deg=8.0"))  # repair config: both miss
    assert prepared_cache.stats == {"hits": 0, "misses": 2}
    f = sorted(tidy_root.glob("*.parquet"))[0]
    st = f.stat()
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # touched input file
    fresh(monkeypatch)
    run_job(job_cfg(tmp_path, tidy_root))
    assert prepared_cache.stats == {"hits": 0, "misses": 2}
    fresh(monkeypatch)
    monkeypatch.setattr(prepared_cache, "code_version", lambda: "0.0.0+other")  # new code version
    run_job(job_cfg(tmp_path, tidy_root))
    assert prepared_cache.stats == {"hits": 0, "misses": 2}


def test_unreadable_entry_is_recomputed(tmp_path, tidy_root, monkeypatch):
    fresh(monkeypatch)
    want = run_job(job_cfg(tmp_path, tidy_root)).metrics
    for p in (tmp_path / "cache" / "prepared").rglob("*.pkl"):
        p.write_bytes(b"torn")
    fresh(monkeypatch)
    got = run_job(job_cfg(tmp_path, tidy_root)).metrics
    assert prepared_cache.stats == {"hits": 0, "misses": 2}
    pd.testing.assert_frame_equal(got, want)


def test_datasets_without_a_file_list_are_not_cached():
    class Opaque:  # reads files it cannot list
        pass

    assert prepared_cache.input_fingerprints(Opaque()) is None
    assert prepared_cache.input_fingerprints(SyntheticDataset(n_subjects=1)) == []


def test_prune_keeps_the_newest_entries_and_skips_one_a_concurrent_worker_removed(tmp_path, monkeypatch):
    from pathlib import Path

    for k in range(prepared_cache.MAX_ENTRIES + 4):
        (tmp_path / f"e{k:02d}").mkdir()
        os.utime(tmp_path / f"e{k:02d}", (1000 + k, 1000 + k))  # e00 oldest
    gone = tmp_path / "e05"
    real_stat = Path.stat

    calls = []

    def stat(self, *a, **k):  # e05 is a folder when listed, then another worker removes it
        if self == gone:
            calls.append(1)
            if len(calls) > 1:
                raise FileNotFoundError(2, "No such file or directory", str(self))
        return real_stat(self, *a, **k)

    monkeypatch.setattr(Path, "stat", stat)
    prepared_cache._prune(tmp_path)
    monkeypatch.setattr(Path, "stat", real_stat)
    assert len(calls) == 2  # is_dir saw it, the mtime look-up did not
    left = sorted(p.name for p in tmp_path.iterdir())
    listed = [k for k in range(prepared_cache.MAX_ENTRIES + 4) if k != 5]
    newest = [f"e{k:02d}" for k in listed[-prepared_cache.MAX_ENTRIES:]]
    assert left == sorted(newest + ["e05"])  # e05 is another worker's business; the 16 newest of the rest stay


def test_a_hit_whose_entry_another_worker_prunes_meanwhile_is_still_a_hit(tmp_path, monkeypatch):
    import shutil

    calls = []
    prepared_cache.cached(tmp_path, "k1", "x.pkl", lambda: calls.append(1) or {"v": 1})
    prepared_cache._memory.clear()  # as in another worker process: only the file
    real_read = prepared_cache._read

    def read_then_pruned(path):
        obj = real_read(path)
        shutil.rmtree(path.parent)  # another worker's _prune, after this one opened the file
        return obj

    monkeypatch.setattr(prepared_cache, "_read", read_then_pruned)
    assert prepared_cache.cached(tmp_path, "k1", "x.pkl", lambda: calls.append(1) or {"v": 2}) == {"v": 1}
    assert calls == [1]  # computed once, then served from the file


def test_fingerprint_paths_are_the_resolved_paths(tmp_path, monkeypatch):
    real = tmp_path / "real"
    real.mkdir()
    for name in ("a.parquet", "b.parquet"):
        (real / name).write_text(name)
    os.symlink(real, tmp_path / "linkdir")
    os.symlink(real / "a.parquet", real / "c.parquet")
    monkeypatch.chdir(tmp_path / "linkdir")
    cases = [str(tmp_path / "linkdir" / "a.parquet"), "a.parquet", "../real/a.parquet", "../linkdir/../real/b.parquet",
             "c.parquet", str(real / "c.parquet"), "./b.parquet", "."]  # fmt: skip
    folders: dict = {}
    for case in cases:
        assert prepared_cache._real_path(case, folders) == str(Path(case).resolve()), case
