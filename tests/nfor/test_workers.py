"""Blocks on worker threads: the same result as inline, torch's thread count restored."""
import threading

import numpy as np
import torch

from pipeline.nfor import NforParams, nfor
from pipeline.nfor.workers import map_blocks, tile_workers
from tests.nfor.halves import step_edge


def test_map_blocks_keeps_job_order_and_runs_on_the_workers_inside_the_block():
    names = lambda _: threading.current_thread().name  # noqa: E731
    assert set(map_blocks(names, range(4))) == {threading.current_thread().name}  # no pool: inline
    before = torch.get_num_threads()
    with tile_workers(3):
        assert torch.get_num_threads() == 1
        assert list(map_blocks(lambda i: i * i, range(20))) == [i * i for i in range(20)]
        assert all(n.startswith("nfor-block") for n in map_blocks(names, range(6)))
    assert torch.get_num_threads() == before


def test_nfor_on_worker_threads_equals_nfor_inline():
    a, b, _ = step_edge(40, sigma=0.1, seed=5)
    params = NforParams(tile=16)  # 9 blocks per step
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        inline = nfor(a, b, params, device="cpu")
        torch.set_num_threads(3)
        pooled = nfor(a, b, params, device="cpu")
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)
    np.testing.assert_array_equal(pooled.color, inline.color)
    np.testing.assert_array_equal(pooled.color_a, inline.color_a)
    assert pooled.stats["solver"] == inline.stats["solver"]


def test_overlapping_blocks_in_two_threads_restore_the_thread_count_when_both_end():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(4)
        first, second = tile_workers(2), tile_workers(2)
        first.__enter__()
        second.__enter__()
        first.__exit__(None, None, None)
        assert torch.get_num_threads() == 1  # the second is still running single-threaded ops
        second.__exit__(None, None, None)
        assert torch.get_num_threads() == 4
    finally:
        torch.set_num_threads(before)
