import numpy as np
import pytest

from pipeline.export.exr import read_exr, read_exr_attrs, write_item_exr
from pipeline.store import DatasetStore


@pytest.mark.pipeline_data
def test_export_tiny_store_item(tiny_store, tmp_path):
    store = DatasetStore(tiny_store)
    item = store.read_item(store.complete_items(split="validation")[0])
    paths = write_item_exr(item, str(tmp_path))
    assert len(paths) == 3 * len(item.ladder) + 1
    spp = item.total_spps[-1]
    full = read_exr(str(tmp_path / f"item{item.index:06d}_full_spp{spp:03d}.exr"))
    for name, arr in item.buffers(spp).items():
        np.testing.assert_array_equal(full[name], arr)
    np.testing.assert_array_equal(read_exr(paths[-1])["color"], item.reference)
    assert read_exr_attrs(paths[0])["scene"] == item.attrs["scene"]
