import os

from pipeline.core.variant import find_libllvm, select_variant


def test_variant_is_a_known_one_and_llvm_when_libllvm_exists():
    v = select_variant()
    assert v in ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
    if find_libllvm() and not os.path.exists("/dev/nvidia0"):
        assert v == "llvm_ad_rgb"
        assert os.environ["DRJIT_LIBLLVM_PATH"]
