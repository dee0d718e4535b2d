import pytest

from pipeline.store.synthetic import synthetic_item


@pytest.fixture(scope="session")
def patch_items():
    """Three small train items and one validation item (24 x 28, total spp 2, 4, 8)."""
    items = [synthetic_item(i, height=24, width=28, ladder=[1, 2, 4]) for i in range(3)]
    return items + [synthetic_item(3, height=24, width=28, ladder=[1, 2, 4], split="validation")]


@pytest.fixture(scope="session")
def patch_store(patch_items, tmp_path_factory) -> str:
    """A patch store of 8 x 8 patches from the train items."""
    from pipeline.patches.extract import extract_patches
    from schemas.run import PatchConfig

    path = str(tmp_path_factory.mktemp("patches") / "p.zarr")
    extract_patches(patch_items, PatchConfig(size=8, per_item=6, seed=0), path)
    return path
