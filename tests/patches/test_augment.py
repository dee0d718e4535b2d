import itertools

import numpy as np

from pipeline.patches.augment import (
    Augmentation,
    AugmentationStats,
    apply_augmentation,
    augment,
    sample_augmentation,
)

H, W = 4, 5


def _tagged(channels: int, tag: float) -> np.ndarray:
    """(H, W, C): value = tag + 10 * channel + 100 * x, so channel and column are readable back."""
    c = np.arange(channels)[None, None, :]
    x = np.arange(W)[None, :, None]
    return np.broadcast_to(tag + 10 * c + 100 * x, (H, W, channels)).astype(np.float32)


def _buffers() -> dict[str, np.ndarray]:
    names = {"color": 3, "color_var": 3, "albedo": 3, "albedo_var": 3, "normal": 3, "normal_var": 3,
             "depth": 1, "depth_var": 1, "visibility": 1, "visibility_var": 1, "reference": 3}
    return {n: _tagged(c, 0.1 * i) for i, (n, c) in enumerate(names.items())}


def _decode(arr: np.ndarray, tag: float) -> tuple[np.ndarray, np.ndarray]:
    """(source channel (C,) read at pixel (0, 0), source column (W,) read from channel 0)."""
    v = arr - tag
    channel = np.rint((v[0, 0] % 100) / 10).astype(int)
    column = np.floor((v[0, :, 0] + 1e-3) / 100).astype(int)
    return channel, column


RGB = ("color", "color_var", "albedo", "albedo_var", "reference")
XYZ = ("normal", "normal_var")


def test_every_combination_keeps_buffers_aligned():
    src = _buffers()
    tags = {n: 0.1 * i for i, n in enumerate(src)}
    for rgb, mirror, xyz in itertools.product(itertools.permutations(range(3)), (False, True),
                                              itertools.permutations(range(3))):
        out = apply_augmentation(src, Augmentation(rgb=rgb, mirror=mirror, xyz=xyz))
        assert set(out) == set(src)
        for name, arr in out.items():
            assert arr.shape == src[name].shape and arr.dtype == np.float32
            channel, column = _decode(arr, tags[name])
            assert list(column) == (list(range(W))[::-1] if mirror else list(range(W))), name
            expected = list(rgb) if name in RGB else list(xyz) if name in XYZ else [0]
            assert list(channel) == expected, name
            perm = expected if len(expected) == 3 else [0]
            cols = np.arange(W)[::-1] if mirror else np.arange(W)
            assert np.array_equal(arr, src[name][:, cols][..., perm]), name


def test_identity_changes_nothing_and_inputs_untouched():
    src = _buffers()
    copy = {k: v.copy() for k, v in src.items()}
    out = apply_augmentation(src, Augmentation())
    for k in src:
        assert np.array_equal(out[k], copy[k])
    apply_augmentation(src, Augmentation(rgb=(2, 1, 0), mirror=True, xyz=(1, 2, 0)))
    for k in src:
        assert np.array_equal(src[k], copy[k])


def test_mirror_works_on_patch_stacks():
    stack = np.random.default_rng(0).random((2, 3, 4, 3), dtype=np.float32)
    out = apply_augmentation({"color": stack}, Augmentation(mirror=True))["color"]
    assert np.array_equal(out, stack[:, :, ::-1, :])


def test_augment_is_seeded_and_covers_all_draws():
    src = _buffers()
    a, aug_a = augment(src, np.random.default_rng(5))
    b, aug_b = augment(src, np.random.default_rng(5))
    assert aug_a == aug_b and all(np.array_equal(a[k], b[k]) for k in a)
    rng = np.random.default_rng(0)
    stats = AugmentationStats()
    draws = set()
    for _ in range(2000):
        _, aug = augment({"depth": src["depth"]}, rng)
        stats.add(aug)
        draws.add((aug.rgb, aug.mirror, aug.xyz))
    assert len(draws) == 72
    assert stats.count == 2000 and 900 < stats.mirrored < 1100
    assert 1500 < stats.rgb_permuted < 1833 and 1500 < stats.xyz_permuted < 1833


def test_rotations_turn_every_buffer_alike_and_leave_normal_components():
    rng = np.random.default_rng(0)
    names = {"color": 3, "color_var": 3, "albedo": 3, "albedo_var": 3, "normal": 3, "normal_var": 3,
             "depth": 1, "depth_var": 1, "visibility": 1, "visibility_var": 1, "reference": 3}
    src = {n: rng.random((2, 6, 6, c), dtype=np.float32) for n, c in names.items()}
    for turns in range(4):
        for mirror in (False, True):
            aug = Augmentation(rgb=(1, 2, 0), mirror=mirror, xyz=(2, 0, 1), quarter_turns=turns)
            out = apply_augmentation(src, aug)
            for name, arr in src.items():
                perm = [1, 2, 0] if name in RGB else [2, 0, 1] if name in XYZ else [0]
                spatial = arr[:, :, ::-1] if mirror else arr
                assert np.array_equal(out[name], np.rot90(spatial, turns, axes=(1, 2))[..., perm]), (name, turns)
    # pixel (y, x) channel c of every buffer reads 1000 y + 10 x + c: after any draw, every buffer's
    # pixel comes from the same source pixel, and each channel group shares one permutation
    y, x, c = np.meshgrid(np.arange(6), np.arange(6), np.arange(3), indexing="ij")
    code = (1000 * y + 10 * x + c).astype(np.float32)
    tagged = {n: code[..., :ch] for n, ch in names.items()}
    for seed in range(30):
        aug = sample_augmentation(np.random.default_rng(seed), rotate=True)
        out = {n: v.astype(int) for n, v in apply_augmentation(tagged, aug).items()}
        for name, arr in out.items():
            assert np.array_equal(arr[..., 0] // 10, out["color"][..., 0] // 10), name
        for group in (RGB, XYZ):
            assert all(np.array_equal(out[n] % 10, out[group[0]] % 10) for n in group)
    turned = [augment(src, np.random.default_rng(s), rotate=True)[1].quarter_turns for s in range(40)]
    assert set(turned) == {0, 1, 2, 3}
    stats = AugmentationStats()
    stats.add(Augmentation(quarter_turns=3))
    assert stats.rotated == 1
