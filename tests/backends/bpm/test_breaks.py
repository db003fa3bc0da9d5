"""The bond store after bonds break: intact segments stay packed, the broken list stays sorted.

The force pass reads intact bonds from one contiguous segment per particle
block (plus one for the cross-block bonds) and the broken bonds from a list
sorted by (segment, key); ``breaks.apply_breaks`` keeps both after every step
that breaks bonds.  These invariants are checked on a run that breaks a few
hundred bonds; the numbers the run produces are checked bitwise against the
previous layout by the engine's regression hashes, and for thread-count
independence in ``test_engine.py``.
"""

import numpy as np

from shapematters import backends
from shapematters.backends.bpm import state as S
from shapematters.backends.checks import QUICK_STATIC


def _broken_run(tiny):
    engine = backends.get("numba", threads=1)
    sim = engine._simulation("static", tiny, QUICK_STATIC, engine.material, 1)
    sim.run(max_steps=QUICK_STATIC.max_steps)
    return sim


def test_every_bond_is_intact_in_its_segment_or_in_the_broken_list(tiny):
    sim = _broken_run(tiny)
    B = sim.B
    bi, bj, d0, _ = sim.initial_bonds
    m = len(bi)
    k = S.n_broken(B)
    assert k > 100  # the run broke bonds (QUICK_STATIC breaks several hundred on tiny)
    assert len(sim.events_frame()) == k
    nblk = len(sim.P.block_start) - 1
    block = np.searchsorted(sim.P.block_start, np.arange(sim.P.pos.shape[0]), side="right") - 1
    intact = []
    for s in range(nblk + 1):
        slots = np.arange(B.seg[s], B.seg[s] + B.count[s])
        keys = B.key[slots]
        assert np.all(np.diff(keys) > 0)  # packed in key order
        np.testing.assert_array_equal(B.i[slots], bi[keys])
        np.testing.assert_array_equal(B.j[slots], bj[keys])
        np.testing.assert_array_equal(B.d0[:, slots], d0[keys].T)
        same = block[B.i[slots]] == block[B.j[slots]]
        if s < nblk:
            assert np.all(same) and np.all(block[B.i[slots]] == s)
        else:
            assert not np.any(same)
        intact.append(keys)
        # broken bonds of the segment: sorted by key, placed among the intact ones
        q = np.arange(B.brk_ptr[s], B.brk_ptr[s + 1])
        assert np.all(np.diff(B.brk_key[q]) > 0)
        if s < nblk:
            np.testing.assert_array_equal(B.brk_lane[q], np.searchsorted(keys, B.brk_key[q]))
    broken = B.brk_key[:k]
    np.testing.assert_array_equal(B.brk_i[:k], bi[broken])
    np.testing.assert_array_equal(B.brk_j[:k], bj[broken])
    every = np.concatenate(intact + [broken])
    np.testing.assert_array_equal(np.sort(every), np.arange(m))  # each bond exactly once
    assert not B.broke.any()  # no flag left over from the last pass


def test_cross_entries_point_into_the_particles_own_lists(tiny):
    sim = _broken_run(tiny)
    B = sim.B
    nblk = len(sim.P.block_start) - 1
    x0 = B.seg[nblk]
    rows = []
    for q in range(B.count[nblk]):
        rows.append((B.i[x0 + q], B.j[x0 + q], *B.xslot[q]))
    k = S.n_broken(B)
    for q in range(B.brk_ptr[nblk], k):
        rows.append((B.brk_i[q], B.brk_j[q], *B.brk_xslot[q]))
    used = []
    for i, j, a, b in rows:
        assert B.xptr[i] <= a < B.xptr[i + 1]
        assert B.xptr[j] <= b < B.xptr[j + 1]
        used += [a, b]
    np.testing.assert_array_equal(np.sort(used), np.arange(len(B.xentry)))  # one owner each
