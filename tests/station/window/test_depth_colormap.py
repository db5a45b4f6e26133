"""Depth → palette index table: reserved no-reading index, linear ramp, clamping."""

from __future__ import annotations

import numpy as np
import pytest

from station.window.depth_colormap import NO_READING_INDEX, apply_table, depth_index_table


def test_table_against_the_formula() -> None:
    table = depth_index_table(800.0, 3500.0)
    assert table.shape == (65536,) and table.dtype == np.uint8
    assert table[0] == NO_READING_INDEX
    d = np.array([1, 799, 800, 2150, 3500, 3501, 65535])
    expected = 1 + np.rint(254 * np.clip((d - 800) / 2700, 0, 1))
    np.testing.assert_array_equal(table[d], expected)
    assert table[2150] == 128  # the middle of the range is the middle of the palette
    assert np.all(np.diff(table[1:].astype(int)) >= 0)  # monotone
    assert table[1:].min() == 1  # only depth 0 maps to the reserved index


def test_apply_table_fills_the_buffer_in_place() -> None:
    rng = np.random.default_rng(1)
    depth = rng.integers(0, 5000, (48, 64)).astype(np.uint16)
    lut = np.arange(65536, dtype=np.uint32) * 3
    out = np.empty(depth.shape, np.uint32)
    result = apply_table(depth, lut, out)
    assert result is out
    np.testing.assert_array_equal(out, depth.astype(np.uint32) * 3)


def test_apply_table_reaches_both_ends_of_the_table_and_takes_a_strided_frame() -> None:
    """Depths 0 and 65 535 mm are looked up, and a view into a larger frame (not contiguous)
    gives what numpy's indexing gives."""
    rng = np.random.default_rng(2)
    frame = rng.integers(0, 65536, (60, 80)).astype(np.uint16)
    frame[0, 0], frame[2, 2] = 0, 65535
    depth = frame[::2, ::2]
    lut = rng.integers(0, 2**32, 65536, dtype=np.uint64).astype(np.uint32)
    out = np.empty(depth.shape, np.uint32)
    apply_table(depth, lut, out)
    np.testing.assert_array_equal(out, lut[depth.astype(np.int64)])
    assert out[0, 0] == lut[0] and out[1, 1] == lut[65535]


def test_bad_range_is_rejected() -> None:
    with pytest.raises(ValueError, match="min_mm < max_mm"):
        depth_index_table(3500.0, 800.0)
