import pytest

from tests.synthetic import synthetic_item


@pytest.fixture(scope="session")
def patch_items():
    """Three small train items and one validation item (24 x 28, total spp 2, 4, 8)."""
    items = [synthetic_item(i, height=24, width=28, ladder=[1, 2, 4]) for i in range(3)]
    return items + [synthetic_item(3, height=24, width=28, ladder=[1, 2, 4], split="validation")]
