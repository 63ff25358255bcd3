"""The compiled solve steps' table readers agree with their layouts, row by row."""

import numpy as np
import pytest

from hexapod_env.walker import array_table as at
from hexapod_env.walker.warm_tables import (
    STANCE,
    WALK,
    StanceArrays,
    WalkArrays,
    stance_views,
    walk_views,
)


@pytest.mark.parametrize(
    ("layout", "views", "names"),
    [(WALK, walk_views, WalkArrays), (STANCE, stance_views, StanceArrays)],
    ids=["walk", "stance"],
)
def test_each_row_is_read_with_its_own_dtype_shape_and_values(layout, views, names):
    """The readers list one typed accessor per row by hand; a row read at another index or
    with another accessor than its layout says would show here as another dtype, shape or
    value (every row holds its own numbers)."""
    arrays = []
    for i, (_, dtype, ndim, _) in enumerate(layout):
        shape = (4,) if ndim == 1 else (2, 3 + i % 3)
        values = np.arange(np.prod(shape)) + 100 * i
        arrays.append((values % 2 if dtype is np.bool_ else values).astype(dtype).reshape(shape))
    read = views(at.pack(layout, arrays))
    assert type(read).__name__ == names.__name__ and read._fields == names._fields
    for (name, dtype, _, _), want, got in zip(layout, arrays, read, strict=True):
        assert got.dtype == dtype and got.shape == want.shape, name
        np.testing.assert_array_equal(got, want, err_msg=name)
