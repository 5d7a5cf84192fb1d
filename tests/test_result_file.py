"""result.npz as rasmc writes it: what numpy.savez_compressed would hold, read by np.load."""

from __future__ import annotations

import zipfile

import numpy as np

from rasmc.results import _savez


def test_savez_holds_what_numpy_writes(tmp_path):
    rng = np.random.default_rng(3)
    arrays = {
        "run_id": np.array("3f2a"),
        "t": np.linspace(0.0, 1.0, 1001),
        "q": rng.normal(size=(1001, 7)),
        "empty": np.zeros((1001, 0)),
        "flags": rng.integers(0, 2, 50).astype(bool),
        "nan": np.array([np.nan, np.inf, -0.0]),
    }
    ours, theirs = tmp_path / "ours.npz", tmp_path / "theirs.npz"
    _savez(ours, arrays)
    np.savez_compressed(theirs, **arrays)
    with np.load(ours) as a, np.load(theirs) as b:
        assert sorted(a.files) == sorted(b.files) == sorted(arrays)
        for name in arrays:
            assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape
            np.testing.assert_array_equal(a[name], b[name])
    with zipfile.ZipFile(ours) as zf:
        assert zf.testzip() is None
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}
    assert ours.stat().st_size < 1.1 * theirs.stat().st_size  # compressed as well
