import os

import numpy as np
import pytest

from pipeline.export.exr import MAX_CHANNELS, read_exr, read_exr_attrs, write_exr, write_item_exr
from pipeline.store.item import FEATURE_CHANNELS, Item, buffer_names
from tests.export.malformed import huge_window, many_channels, truncated


def _item(index: int = 17, ladder: tuple[int, ...] = (2, 4), h: int = 5, w: int = 7) -> Item:
    rng = np.random.default_rng(0)
    halves = {
        half: {n: rng.normal(0, 10, (len(ladder), h, w, FEATURE_CHANNELS[n.removesuffix("_var")])).astype(np.float32)
               for n in buffer_names()}
        for half in ("A", "B")
    }
    halves["A"]["color"][0, 0, 0] = 1e30  # HDR range and float32 exactness
    return Item(index, list(ladder), halves, rng.random((h, w, 3), dtype=np.float32), {"scene": "box", "split": "test"})


def test_write_item_exr_round_trips_exactly(tmp_path):
    item = _item()
    paths = write_item_exr(item, str(tmp_path))
    names = [os.path.basename(p) for p in paths]
    assert names == [
        "item000017_A_spp002.exr", "item000017_A_spp004.exr", "item000017_B_spp002.exr", "item000017_B_spp004.exr",
        "item000017_full_spp004.exr", "item000017_full_spp008.exr", "item000017_reference.exr",
    ]
    expected = [item.half(h, s) for h in "AB" for s in item.ladder] + [item.buffers(s) for s in item.total_spps]
    expected.append({"color": item.reference})
    for path, bufs in zip(paths, expected):
        got = read_exr(path)
        assert set(got) == set(bufs)
        for name in bufs:
            assert got[name].dtype == np.float32
            np.testing.assert_array_equal(got[name], bufs[name])
    assert read_exr_attrs(paths[1]) == {"item": 17, "half": "A", "spp": 4, "scene": "box"}
    assert read_exr_attrs(paths[5]) == {"item": 17, "half": "full", "spp": 8, "scene": "box"}
    assert read_exr_attrs(paths[6]) == {"item": 17, "half": "reference", "scene": "box"}
    item.attrs["reference"] = {"kind": "path_traced", "spp": 256}
    assert read_exr_attrs(write_item_exr(item, str(tmp_path))[-1])["spp"] == 256


def test_channel_names_and_compression(tmp_path):
    import OpenEXR

    path = write_item_exr(_item(ladder=[1]), str(tmp_path))[0]
    with OpenEXR.File(path, header_only=True) as f:
        header = dict(f.header())
    names = {c.name for c in header["channels"]}
    expected = {f"{f}{v}.{s}" for f, ss in {"color": "RGB", "albedo": "RGB", "normal": "XYZ", "depth": "Z",
                                            "visibility": "Y"}.items() for v in ("", "_var") for s in ss}
    assert names == expected
    assert header["compression"] == OpenEXR.ZIP_COMPRESSION


def test_write_exr_rejects_unknown_layers_and_wrong_channel_counts(tmp_path):
    with pytest.raises(ValueError, match="unknown"):
        write_exr(str(tmp_path / "x.exr"), {"motion": np.zeros((2, 2, 2), np.float32)}, {})
    with pytest.raises(ValueError, match="shape"):
        write_exr(str(tmp_path / "x.exr"), {"depth": np.zeros((2, 2, 3), np.float32)}, {})


def test_malformed_files_are_refused_from_their_header(tmp_path):
    import resource
    import time

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"data window 200000 x 200000 px is outside"):
        read_exr(str(huge_window(tmp_path / "huge.exr")))
    assert time.perf_counter() - start < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100_000  # KiB: nothing allocated
    with pytest.raises(ValueError, match=f"{MAX_CHANNELS + 1} channels"):
        read_exr(str(many_channels(tmp_path / "wide.exr", MAX_CHANNELS + 1)))
    (tmp_path / "text.exr").write_text("not an image")
    with pytest.raises(ValueError, match="not an OpenEXR file"):
        read_exr(str(tmp_path / "text.exr"))
    with pytest.raises(ValueError, match="not an OpenEXR file"):
        read_exr_attrs(str(tmp_path / "text.exr"))
    cut = truncated(tmp_path / "cut.exr", {"color": np.random.default_rng(0).random((64, 64, 3), dtype=np.float32)})
    with pytest.raises(ValueError, match="cut.exr"):
        read_exr(str(cut))
