"""The strut sizes along a correction against the rule written out step by step.

The rule (docstring of ``assign_struts``): each strut starts on the given size, or on the size
that holds its length for the most steps from step 0 (the shorter of equals); where the next
length leaves the current size it changes to the size that holds both the current and the
next length for the most steps ahead (the shorter of equals); a length no size can take is
refused naming the strut and the step. The reference below walks the steps one at a time
with ``StrutSize.holds``; the code under test must agree on every size, change and refusal.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsfixator_core.errors import StrutRangeError
from gsfixator_core.planning.struts import StrutCatalogue, StrutSize, assign_struts


def _catalogue(bounds: list[tuple[float, float]]) -> StrutCatalogue:
    return StrutCatalogue(
        "test",
        tuple(
            StrutSize(f"S{k}", lo, hi, lo - 10.0, 1.0, "red")
            for k, (lo, hi) in enumerate(sorted(bounds))
        ),
    )


def _reference(
    catalogue: StrutCatalogue, lengths: np.ndarray, initial: tuple[str, ...] | None
) -> tuple[np.ndarray, list[tuple[int, int, str, str]]] | tuple[int, int]:
    """Sizes and changes ``(strut, step, from, to)``, or the refusal's ``(strut, step)``."""
    sizes = catalogue.sizes

    def run(k: int, col: np.ndarray, start: int) -> int:
        n = 0
        for v in col[start:]:
            if not sizes[k].holds(float(v)):
                break
            n += 1
        return n

    index = np.zeros(lengths.shape, dtype=np.int64)
    changes: list[tuple[int, int, str, str]] = []
    for j in range(6):
        col = lengths[:, j]
        if initial is not None:
            current = [s.name for s in sizes].index(initial[j])
            if not sizes[current].holds(float(col[0])):
                return (j + 1, 0)
        else:
            runs = [run(k, col, 0) for k in range(len(sizes))]
            if max(runs) == 0:
                return (j + 1, 0)
            current = runs.index(max(runs))
        index[0, j] = current
        for i in range(1, col.shape[0]):
            if not sizes[current].holds(float(col[i])):
                ahead = [
                    (run(k, col, i), -k)
                    for k in range(len(sizes))
                    if sizes[k].holds(float(col[i - 1]))
                ]
                best, neg_k = max(ahead, default=(0, 0))
                if best == 0:
                    return (j + 1, i)
                changes.append((j + 1, i, sizes[current].name, sizes[-neg_k].name))
                current = -neg_k
            index[i, j] = current
    return index, sorted(changes, key=lambda c: (c[1], c[0]))


@st.composite
def _bounds(draw: st.DrawFn) -> list[tuple[float, float]]:
    """Sizes on a 10 mm grid, each overlapping the next (now and then leaving a gap: the
    refusals), and sometimes a longer size across several (with the 10 mm grid, several
    sizes often hold a strut to the end of the correction: the ties the rule settles)."""
    low = 10.0 * draw(st.integers(6, 10))
    out: list[tuple[float, float]] = []
    for _ in range(draw(st.integers(1, 6))):
        high = low + 10.0 * draw(st.integers(3, 10))
        out.append((low, high))
        low = high - 10.0 * draw(st.integers(-1, 4))
    for _ in range(draw(st.integers(0, 2))):
        first = 10.0 * draw(st.integers(6, 30))
        out.append((first, first + 10.0 * draw(st.integers(5, 20))))
    return list({b[0]: b for b in out}.values())


@settings(max_examples=400, deadline=None)
@given(
    bounds=_bounds(),
    steps=st.integers(1, 60),
    seed=st.integers(0, 2**32 - 1),
    with_initial=st.booleans(),
)
def test_sizes_and_changes_follow_the_rule(
    bounds: list[tuple[float, float]], steps: int, seed: int, with_initial: bool
) -> None:
    catalogue = _catalogue(bounds)
    rng = np.random.default_rng(seed)
    # Most struts start inside a size (a few anywhere: the refusals at step 0).
    inside = [rng.uniform(s.min_length_mm, s.max_length_mm) for s in catalogue.sizes]
    start = np.where(rng.random(6) < 0.9, rng.choice(inside, 6), rng.uniform(50.0, 420.0, 6))
    rate = rng.uniform(-2.5, 2.5, 6)
    lengths = start + np.arange(steps + 1)[:, None] * rate
    if rng.random() < 0.8:  # most stay within the catalogue's lengths (a gap still refuses)
        lengths = np.clip(
            lengths, catalogue.sizes[0].min_length_mm, max(s.max_length_mm for s in catalogue.sizes)
        )
    # Some lengths land exactly on a size's end, where the tolerance of holds decides.
    ends = np.array([b for s in catalogue.sizes for b in (s.min_length_mm, s.max_length_mm)])
    snap = rng.random(lengths.shape) < 0.1
    lengths[snap] = rng.choice(ends, int(snap.sum()))
    initial = (
        tuple(str(rng.choice([s.name for s in catalogue.sizes])) for _ in range(6))
        if with_initial
        else None
    )
    expected = _reference(catalogue, lengths, initial)
    if isinstance(expected[0], int):
        with pytest.raises(StrutRangeError) as refused:
            assign_struts(catalogue, lengths, initial_sizes=initial)
        assert refused.value.values["strut"] == expected[0]
        assert refused.value.values["step"] == expected[1]
        return
    index, changes = expected
    got = assign_struts(catalogue, lengths, initial_sizes=initial)
    np.testing.assert_array_equal(got.size_index, index)
    assert [(c.strut, c.step, c.from_size, c.to_size) for c in got.changes] == changes
    for c in got.changes:
        assert c.length_mm == lengths[c.step - 1, c.strut - 1]


def test_a_change_between_equal_sizes_takes_the_shorter() -> None:
    # A holds 120-150 mm (steps 0-3); at 160 mm (step 4) the strut leaves it. B (140-200)
    # and C (145-250) both hold 150 mm and every length after it, to the end: equal runs,
    # so the shorter size, B (sizes are ordered by their shortest length).
    catalogue = _catalogue([(100.0, 150.0), (140.0, 200.0), (145.0, 250.0)])
    rising = np.arange(120.0, 191.0, 10.0)
    lengths = np.column_stack([rising] + [np.full(rising.shape, 110.0)] * 5)
    got = assign_struts(catalogue, lengths)
    assert [(c.strut, c.step, c.from_size, c.to_size) for c in got.changes] == [(1, 4, "S0", "S1")]
    assert got.changes[0].length_mm == 150.0
    assert list(got.size_index[:, 0]) == [0, 0, 0, 0, 1, 1, 1, 1]
