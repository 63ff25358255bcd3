"""Fixed arrays passed to kernels as a table of addresses: packing checks and round trip."""

import numpy as np
import pytest

from hexapod_env.jit import kernel
from hexapod_env.walker import array_table as at

LAYOUT = (
    ("vector", np.float64, 1, True),
    ("matrix", np.float64, 2, True),
    ("index", np.int64, 1, True),
)


@kernel
def _double_in_place(table):
    vector, matrix, index = at.f64(table, 0), at.f64_2d(table, 1), at.i64(table, 2)
    for i in range(vector.shape[0]):
        vector[i] *= 2.0
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            matrix[i, j] *= 2.0
    for i in range(index.shape[0]):
        index[i] *= 2
    return vector.shape[0], matrix.shape[0], matrix.shape[1], index.shape[0]


def test_a_kernel_reads_and_writes_the_packed_arrays_in_place():
    rng = np.random.default_rng(0)
    vector, matrix, index = rng.normal(size=5), rng.normal(size=(3, 4)), np.arange(7)
    before = [a.copy() for a in (vector, matrix, index)]
    table = at.pack(LAYOUT, (vector, matrix, index))
    assert table.dtype == np.int64 and table.shape == (3, 3)
    assert _double_in_place(table) == (5, 3, 4, 7)
    for a, b in zip((vector, matrix, index), before, strict=True):
        np.testing.assert_array_equal(a, 2 * b)  # exact: a doubling


def test_views_of_a_bigger_array_are_packed_at_their_own_address():
    base = np.zeros((4, 6))
    table = at.pack(LAYOUT[:2], (base[2], base[1:3]))
    _double_in_place_first_two(table)
    assert base[0].sum() == 0.0 and base[3].sum() == 0.0
    np.testing.assert_array_equal(base[2], np.full(6, 1.0 + 2.0))  # in both views
    np.testing.assert_array_equal(base[1], np.full(6, 2.0))


@kernel
def _double_in_place_first_two(table):
    vector, matrix = at.f64(table, 0), at.f64_2d(table, 1)
    for i in range(vector.shape[0]):
        vector[i] += 1.0
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            matrix[i, j] += 2.0


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ((np.zeros(3), np.zeros((2, 2))), "needs 3 arrays"),
        ((np.zeros(3, dtype=np.float32), np.zeros((2, 2)), np.arange(2)), "'vector' must be"),
        (
            (np.zeros(3), np.zeros(4), np.arange(2)),
            "'matrix' must be a 2-D float64 array, got float64, 1-D",
        ),
        ((np.zeros(3), np.zeros((2, 2)), np.arange(2.0)), "'index' must be a 1-D int64 array"),
        ((np.zeros(6)[::2], np.zeros((2, 2)), np.arange(2)), "'vector' must be C-contiguous"),
        ((np.zeros(3), np.zeros((4, 4))[:, :2], np.arange(2)), "'matrix' must be C-contiguous"),
        (([0.0, 1.0], np.zeros((2, 2)), np.arange(2)), "got list"),
    ],
)
def test_pack_refuses_arrays_that_do_not_fit_their_row(arrays, message):
    with pytest.raises(ValueError, match=message):
        at.pack(LAYOUT, arrays)


def test_pack_refuses_a_read_only_array_in_a_row_the_kernel_writes():
    frozen = np.zeros(3)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="'vector' is written by the kernel"):
        at.pack(LAYOUT, (frozen, np.zeros((2, 2)), np.arange(2)))
    read_only = (("vector", np.float64, 1, False),)
    assert at.pack(read_only, (frozen,))[0, 1] == 3
