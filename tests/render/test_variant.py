import os
import re

from pipeline.core.variant import find_libllvm, select_variant


def test_the_chosen_variant_is_active_and_llvm_when_a_new_libllvm_exists():
    import mitsuba as mi

    v = select_variant()
    assert v == mi.variant()
    if find_libllvm() and not os.path.exists("/dev/nvidia0"):
        assert v == "llvm_ad_rgb"
        lib = os.environ["DRJIT_LIBLLVM_PATH"]
        assert os.path.isfile(lib) and int(re.search(r"libLLVM(?:-|\.so\.)(\d+)", lib).group(1)) >= 16


def test_every_store_and_item_records_the_variant_that_rendered_it(tiny_store):
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    assert store.attrs["variant"] == select_variant()
    assert {store.item_attrs(i)["variant"] for i in store.complete_items()} == {select_variant()}
