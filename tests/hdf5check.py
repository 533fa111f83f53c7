"""Test helper: two HDF5 datasets stored alike, byte for byte.

Compares what a reader sees (shape, type, values, attributes with their stored types) and how the
dataset is stored (creation properties, filters, every stored chunk's bytes), so two writing paths
can be checked to produce the same file content.
"""

from __future__ import annotations

import h5py
import numpy as np
from numpy.testing import assert_array_equal


def assert_same_dataset(a: h5py.Dataset, b: h5py.Dataset, name: str) -> None:
    """Assert ``a`` and ``b`` equal in layout, filters, values, attributes and stored chunk bytes.

    Dimension-scale attributes (DIMENSION_LIST, REFERENCE_LIST) hold object references that differ
    between files; only their presence is compared.  ``name`` labels a failure.
    """
    assert (a.shape, a.dtype, a.chunks, a.compression, a.compression_opts, a.shuffle) == \
           (b.shape, b.dtype, b.chunks, b.compression, b.compression_opts, b.shuffle), name
    assert a.id.get_create_plist().equal(b.id.get_create_plist()) and a.id.get_type() == b.id.get_type(), name
    assert_array_equal(a[()], b[()], err_msg=name)
    assert sorted(a.attrs) == sorted(b.attrs), name
    for key in a.attrs:
        if key not in ("DIMENSION_LIST", "REFERENCE_LIST"):
            assert a.attrs.get_id(key).get_type() == b.attrs.get_id(key).get_type(), (name, key)
            assert_array_equal(a.attrs[key], b.attrs[key], err_msg=f"{name}: {key}")
    if a.chunks is not None:
        grid = [range(0, n, c) for n, c in zip(a.shape, a.chunks, strict=True)]
        for corner in np.array(np.meshgrid(*grid, indexing="ij")).reshape(a.ndim, -1).T:
            assert a.id.read_direct_chunk(tuple(corner)) == b.id.read_direct_chunk(tuple(corner)), name
