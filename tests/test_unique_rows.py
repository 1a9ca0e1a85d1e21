"""`vip.sim.policy.unique_rows` gives `np.unique(axis=0)`'s answer exactly: the batch a network sees
(which rows, in which order) must not change with the faster way of finding it."""
import numpy as np
import pytest

from vip.sim.policy import unique_rows


def reference(x):
    flat = x.reshape(x.shape[0], -1)
    if flat.shape[0] < 2:
        return None
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    return None if first.size == flat.shape[0] else (first, inverse.reshape(-1))


def windows(rng, n, w, dtype, repeat):
    x = rng.normal(size=(n, w, 3)).astype(dtype)
    x[:, :, 2] = rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0], size=(n, w))  # deflections: few values, ties across rows
    k = int(n * repeat)
    if k and n > 1:
        x[:k] = x[rng.integers(0, n, size=k)]
    return x


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("n,repeat", [(1, 0.0), (2, 1.0), (3, 0.0), (7, 0.6), (60, 0.5), (330, 0.3), (990, 0.9)])
def test_same_answer_as_numpy(dtype, n, repeat):
    rng = np.random.default_rng(n)
    for _ in range(5):
        x = windows(rng, n, 11, dtype, repeat)
        want, got = reference(x), unique_rows(x)
        assert (want is None) == (got is None)
        if want is not None:
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])


def test_minus_zero_is_zero_and_the_first_occurrence_represents():
    x = np.zeros((4, 2, 3), dtype=np.float32)
    x[0, 0, 0] = -0.0
    x[2, 1, 1] = 1.0
    x[3, 1, 1] = 1.0
    first, inverse = unique_rows(x)
    want = reference(x)
    np.testing.assert_array_equal(first, want[0])
    np.testing.assert_array_equal(inverse, want[1])
    assert list(first) == [0, 2]  # rows 0 (-0.0) and 1 (+0.0) are one window, represented by row 0


def test_rows_with_nan_take_numpy():
    x = np.ones((5, 2, 3))
    x[1, 0, 0] = np.nan
    x[3, 0, 0] = np.nan
    want, got = reference(x), unique_rows(x)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_rows_one_bit_apart_are_distinct(dtype):
    x = np.ones((6, 4, 3), dtype=dtype)
    words = x.view(np.uint32 if dtype is np.float32 else np.uint64)
    for i in range(1, 6):
        words[i, i % 4, i % 3] ^= 1  # the last bit of one value
    assert unique_rows(x) is None and reference(x) is None
    x[5] = x[1]
    np.testing.assert_array_equal(unique_rows(x)[0], reference(x)[0])


def test_colliding_hashes_leave_it_to_the_exact_search(monkeypatch):
    """The hash only decides whether the exact search runs: all rows hashing alike changes nothing."""
    from vip.sim import policy

    monkeypatch.setattr(policy, "_HASH_WEIGHTS", np.zeros_like(policy._HASH_WEIGHTS))
    rng = np.random.default_rng(3)
    for repeat in (0.0, 0.5):
        x = windows(rng, 40, 11, np.float32, repeat)
        want, got = reference(x), unique_rows(x)
        assert (want is None) == (got is None) == (repeat == 0.0)
        if want is not None:
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])


def test_rows_wider_than_the_hash_take_the_exact_search():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(5, 700, 3)).astype(np.float32)  # 2100 values per row
    assert unique_rows(x) is None
    x[4] = x[0]
    np.testing.assert_array_equal(unique_rows(x)[0], reference(x)[0])
