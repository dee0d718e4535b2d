"""TZA archives: OIDN's own blobs round-trip bit for bit; bad archives and tensors are refused."""
import numpy as np
import pytest

from pipeline.oidn.tza import TZAError, read_tza, write_tza
from pipeline.oidn.weights import NETWORKS, stock_blob


@pytest.mark.parametrize("name", list(NETWORKS))
def test_every_stock_blob_round_trips_bit_exact(name):
    blob = stock_blob(name)
    tensors = read_tza(blob)
    assert all(t.dtype == np.float16 for t in tensors.values())
    assert write_tza(tensors) == blob


def test_own_tensors_round_trip_as_fp16_in_order():
    rng = np.random.default_rng(0)
    tensors = {"b.weight": rng.standard_normal((4, 3, 3, 3)).astype(np.float32), "b.bias": rng.standard_normal(4),
               "a.weight": rng.standard_normal((2, 4, 3, 3))}
    back = read_tza(write_tza(tensors))
    assert list(back) == list(tensors)
    for name, t in tensors.items():
        assert back[name].dtype == np.float16 and np.array_equal(back[name], t.astype(np.float16))


def test_bad_archives_and_tensors_are_refused_naming_the_problem():
    blob = write_tza({"w": np.ones((1, 1, 3, 3)), "b": np.ones(1)})
    with pytest.raises(TZAError, match="magic"):
        read_tza(b"\0\0" + blob[2:])
    with pytest.raises(TZAError, match="truncated|past the end"):
        read_tza(blob[:len(blob) - 20])
    with pytest.raises(TZAError, match="3 dimensions"):
        write_tza({"w": np.ones((2, 3, 3))})
    with pytest.raises(TZAError, match="65504"):
        write_tza({"w": np.full(3, 7e4)})
