"""``envtool.core._shared.arrays``: row gathers against numpy's fancy indexing, the median
against ``np.median``, the non-finite count."""

import warnings

import numpy as np
import pytest

from envtool.core._shared.arrays import (
    FLOAT32_MAX,
    as_rows,
    count_nonfinite,
    gather_rows,
    median,
    saturate,
)


@pytest.mark.parametrize("row_shape", [(), (1,), (3,), (4,), (4, 3)])
def test_gather_rows_equals_fancy_indexing(row_shape):
    rng = np.random.default_rng(7)
    table = rng.standard_normal((50, *row_shape)).astype(np.float32)
    table[3] = np.nan  # NaN payloads and signs travel as bytes
    table[4] = -0.0
    index = rng.integers(0, 50, 200)
    picked = gather_rows(as_rows(table), index, row_shape)
    assert picked.shape == (200, *row_shape) and picked.dtype == np.float32
    np.testing.assert_array_equal(picked.view(np.uint32), table[index].view(np.uint32))


def test_as_rows_of_a_strided_or_float64_table_gathers_its_values():
    table = np.arange(60, dtype=np.float64).reshape(10, 6)[:, ::2]  # not contiguous, float64
    picked = gather_rows(as_rows(table), np.array([9, 0, 9]), (3,))
    np.testing.assert_array_equal(picked, table[[9, 0, 9]].astype(np.float32))


def test_gather_rows_refuses_an_index_outside_the_table():
    with pytest.raises(IndexError):
        gather_rows(as_rows(np.zeros((4, 3), np.float32)), np.array([4]), (3,))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("shape", [(1,), (2,), (7,), (10,), (4097,), (4098,), (9, 12)])
def test_median_is_numpys(shape, dtype):
    rng = np.random.default_rng(shape[0])
    values = (rng.random(shape) * 50).astype(dtype)
    values.reshape(-1)[: values.size // 3] = values.flat[0]  # ties
    assert median(values) == float(np.median(values))


def test_the_median_of_nothing_is_nan():
    assert np.isnan(median(np.zeros(0, np.float32)))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_finite_samples_whose_sum_overflows_count_as_finite(dtype):
    # a float32 array's own sum overflows here, silently; the float64 sum then
    # tells the samples are finite, and the exact count finds the one infinity
    values = np.full(1000, 3e38, dtype)
    values[::2] = -3e38 if dtype == np.float64 else 3e38
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert count_nonfinite(values) == 0
        values[7] = np.inf
        assert count_nonfinite(values) == 1


def test_counting_infinities_of_both_signs_warns_of_nothing():
    values = np.array([1.0, np.inf, -np.inf, np.nan], np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert count_nonfinite(values) == 3


def test_saturate_turns_infinities_into_the_float32_extremes_in_place():
    values = np.array([np.inf, -np.inf, np.nan, 2.5, -3e38], np.float32)
    same = saturate(values)
    assert same is values
    assert values[0] == FLOAT32_MAX == np.finfo(np.float32).max and values[1] == -FLOAT32_MAX
    assert np.isnan(values[2]) and values[3] == 2.5 and values[4] == np.float32(-3e38)
