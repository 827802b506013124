"""Only the noise samples a tick uses are drawn (adcs_opt.sim.noise): counts, layout and chunk
independence of the draws."""

from __future__ import annotations

import numpy as np
import pytest

from adcs_opt.sim.noise import NoiseStream


@pytest.mark.parametrize("k0, ticks", [(0, 1), (0, 10), (3, 17), (9, 1), (10, 0), (12345, 777)])
def test_count_is_the_number_of_due_entries(k0, ticks):
    ns = NoiseStream([1, 1, 10, 10, 10, 3, 7])
    assert ns.count(k0, ticks) == int(ns.due(k0, ticks).sum())


def test_expand_places_each_tick_its_due_entries_in_vector_order():
    ns = NoiseStream([1, 2, 2, 1])
    full = ns.expand(np.arange(1.0, 1.0 + ns.count(1, 4)), 1, 4)
    # Ticks 1..4: entries 1-2 (ratio 2) are due on ticks 2 and 4 only.
    np.testing.assert_array_equal(
        full.T,
        [[1, 0, 0, 2], [3, 4, 5, 6], [7, 0, 0, 8], [9, 10, 11, 12]],
    )
    assert full.flags.f_contiguous


def test_the_draws_do_not_depend_on_the_chunk_length():
    ns = NoiseStream([1, 1, 1, 10, 10, 10, 5])
    whole = ns.expand(ns.draw(np.random.default_rng(7), 0, 1000), 0, 1000)
    rng = np.random.default_rng(7)
    parts, k = [], 0
    for n in (1, 9, 13, 377, 600):
        parts.append(ns.expand(ns.draw(rng, k, n), k, n))
        k += n
    np.testing.assert_array_equal(np.hstack(parts), whole)


def test_bad_ratios_and_sizes_are_rejected():
    with pytest.raises(ValueError, match="positive integers"):
        NoiseStream([1, 0])
    with pytest.raises(ValueError, match="need 2"):
        NoiseStream([1, 2]).expand(np.zeros(3), 0, 1)


def test_due_flag_is_exact_for_whole_ticks_far_beyond_any_run():
    """The loop's sampling flag (floor instead of fmod) equals ``k % r == 0`` for whole ``k``, also
    where ``k / r`` is inexact: every multiple and its neighbours, up to 2^50 ticks."""
    from adcs_opt.sim.loop import due_flag

    rng = np.random.default_rng(3)
    for r in (1, 2, 3, 7, 10, 20, 50, 600):
        m = rng.integers(0, 2**50 // r, size=2000)
        k = np.concatenate([m * r, m * r + 1, m * r - 1, np.arange(0, 5 * r)])
        k = k[k >= 0]
        np.testing.assert_array_equal(due_flag(k.astype(float), float(r)), k % r == 0)
