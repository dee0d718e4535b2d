"""Window views and box sums against their definitions."""
import torch

from pipeline.nfor.tiles import box_sum, window_view


def test_window_view_holds_every_offset_of_every_pixel_without_a_copy():
    x = torch.arange(2 * 9 * 8, dtype=torch.float32).view(1, 2, 9, 8)
    view = window_view(x, 2)  # (1, 2, 5, 5, 5, 4)
    assert view.shape == (1, 2, 5, 5, 5, 4) and view.data_ptr() == x.data_ptr()
    for a in range(5):
        for b in range(5):
            torch.testing.assert_close(view[:, :, a, b], x[:, :, a:a + 5, b:b + 4])


def test_box_sum_is_the_sum_over_each_box():
    x = torch.rand(2, 3, 4, 13, 11, generator=torch.Generator().manual_seed(0))
    for r in (0, 1, 3):
        n = 2 * r + 1
        expect = torch.zeros(2, 3, 4, 13 - 2 * r, 11 - 2 * r)
        for dy in range(n):
            for dx in range(n):
                expect += x[..., dy:dy + 13 - 2 * r, dx:dx + 11 - 2 * r]
        torch.testing.assert_close(box_sum(x, r), expect, rtol=1e-6, atol=1e-6)


def test_balanced_tile_gives_every_thread_a_block():
    from pipeline.nfor.tiles import balanced_tile, tiles

    assert balanced_tile(64, 64, 64, 1) == 64  # one thread: the configured tile
    assert balanced_tile(64, 64, 64, 2) == 32 and len(list(tiles(64, 64, 32))) == 4
    assert balanced_tile(128, 128, 64, 2) == 64  # four blocks already
    assert balanced_tile(20, 20, 64, 8) == 16  # never below the smallest tile
