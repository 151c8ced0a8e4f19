"""resample_cycles: all cycles of a trial at once, the same floats as resample_cycle per cycle."""
import numpy as np
import pytest

from .conftest import require_shared_data
from gaitexp.cycles import cycles_from_heel_strikes, resample_cycle, resample_cycles
from gaitexp.profiles import PHASE_GRID, SIGNALS


def _per_cycle(signals, time_s, starts, ends, grid) -> np.ndarray:
    """The reference: one resample_cycle (np.interp per signal) per cycle."""
    out = np.empty((len(signals), len(starts), len(grid)))
    for c, (a, b) in enumerate(zip(starts, ends)):
        out[:, c] = resample_cycle(signals, time_s, int(a), int(b), grid)
    return out


def _random_case(rng, kind: int):
    n = int(rng.integers(3, 80))
    t = np.cumsum(rng.uniform(0.001, 0.02, n))
    if kind % 3 == 0:  # 200 Hz stamps: phases that land exactly on grid points
        t = np.arange(n) / 200.0
    v = rng.normal(size=n) * 30
    if kind % 2:
        v[rng.integers(0, n, 3)] = np.nan
    if kind % 5 == 0:
        v[rng.integers(0, n, 2)] = rng.choice([np.inf, -np.inf])
    if kind % 7 == 0:
        v[: n // 2] = 4.0  # flat runs (equal ends around a NaN)
        v[n // 4] = np.nan
    hs = np.sort(rng.choice(n, size=int(rng.integers(2, min(n, 9))), replace=False))
    starts, ends = hs[:-1], hs[1:]
    if kind % 4 == 1:  # not consecutive: every other cycle
        starts, ends = starts[::2], ends[::2]
    if kind % 4 == 2:
        grid = np.sort(np.r_[rng.uniform(-0.2, 1.2, 25), 0.0, 1.0, 0.5])  # points outside 0..1 too
    elif kind % 4 == 3:
        grid = np.linspace(0, 1, 21)
    else:
        grid = PHASE_GRID
    return [v, -2 * v], t, starts, ends, grid


@pytest.mark.parametrize("seed", range(6))
def test_equal_to_np_interp_per_cycle_on_random_cycles(seed):
    rng = np.random.default_rng(seed)
    for kind in range(200):
        signals, t, starts, ends, grid = _random_case(rng, kind)
        got = resample_cycles(signals, t, starts, ends, grid)
        np.testing.assert_array_equal(got, _per_cycle(signals, t, starts, ends, grid), err_msg=f"seed {seed} case {kind}")


def test_a_grid_point_that_rounds_across_a_sample_is_placed_by_the_exact_phase():
    # cycle index + phase / 2 rounds at large cycle numbers: phases 1 ulp apart around a grid point
    g = 0.3
    t_cycle = np.array([0.0, np.nextafter(g, 0), np.nextafter(g, 1), 1.0])
    starts = np.arange(0, 4 * 3000, 4)
    t = np.concatenate([k * 2.0 + t_cycle for k in range(3000)])
    # a cycle ends at its own last sample: cycles are starts[c]..starts[c] + 3
    v = np.tile([0.0, 10.0, 20.0, 30.0], 3000)
    got = resample_cycles([v], t, starts, starts + 3, np.array([0.0, g, 1.0]))
    np.testing.assert_array_equal(got, _per_cycle([v], t, starts, starts + 3, np.array([0.0, g, 1.0])))


def test_no_cycles_and_the_shape():
    t = np.arange(10) / 100.0
    assert resample_cycles([t, t], t, [], [], PHASE_GRID).shape == (2, 0, len(PHASE_GRID))
    assert resample_cycles([t], t, [0, 4], [4, 9], PHASE_GRID).shape == (1, 2, len(PHASE_GRID))


@pytest.mark.real_data
def test_equal_to_np_interp_per_cycle_on_every_shared_recording():
    from gaitexp.datasets.tidy import TidyDataset

    trials = TidyDataset(root=str(require_shared_data() / "real")).load()
    n_cycles = 0
    for trial in trials:
        valid = cycles_from_heel_strikes(trial).valid_columns()
        cols = [trial.column(s) for s in SIGNALS if trial.column(s) is not None]
        got = resample_cycles(cols, trial.time_s, valid["start"], valid["end"], PHASE_GRID)
        np.testing.assert_array_equal(got, _per_cycle(cols, trial.time_s, valid["start"], valid["end"], PHASE_GRID))
        n_cycles += len(valid["start"])
    assert n_cycles > 1000
