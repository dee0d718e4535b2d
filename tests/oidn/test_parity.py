"""Parity on pipeline renders: the torch forward with OIDN's weights against OIDN itself, for
every network OIDN ships; OIDN run with user weights against the torch forward of those weights."""
import numpy as np
import pytest
import torch

from pipeline.oidn.denoiser import OIDNNetwork
from pipeline.oidn.network import from_weights, to_weights
from pipeline.oidn.runtime import run_filter
from pipeline.oidn.tza import write_tza
from pipeline.oidn.weights import NETWORKS, filter_flags, stock_blob, stock_weights
from pipeline.score.metrics import relmse

PARITY = 1e-5


@pytest.fixture(scope="module")
def renders(tiny_store) -> list[dict[str, np.ndarray]]:
    """The tiny store's held-out items at their lowest and highest spp, the second cropped to an
    unaligned 27 x 30 (the U-Net pads to multiples of 16)."""
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    item = store.read_item((store.complete_items("test") + store.complete_items("validation"))[0])
    low, high = item.buffers(item.total_spps[0]), item.buffers(item.total_spps[-1])
    return [low, {k: np.ascontiguousarray(v[2:29, 1:31]) for k, v in high.items()}]


@pytest.mark.pipeline_data
@pytest.mark.parametrize("name", list(NETWORKS))
def test_torch_forward_reproduces_oidn_for_every_network(name, renders):
    spec, net = NETWORKS[name], OIDNNetwork.stock(name)
    for i, buffers in enumerate(renders):
        images = {slot: buffers[slot] for slot in spec.buffers}
        stock = run_filter(images, spec.quality, **filter_flags(spec))
        ours = net.denoise(**images)
        assert ours.shape == stock.shape and ours.dtype == np.float32
        assert relmse(ours, stock) <= PARITY, (name, relmse(ours, stock))
        assert i or relmse(stock, images[spec.buffers[0]]) > 1e-3  # the filter changed the noisy input


@pytest.mark.pipeline_data
@pytest.mark.parametrize("name", ["rt_hdr_small", "rt_hdr_alb_nrm", "rt_hdr_calb_cnrm_large"])
def test_stock_blob_handed_back_gives_the_stock_output(name, renders):
    spec = NETWORKS[name]
    images = {slot: renders[1][slot] for slot in spec.buffers}
    stock = run_filter(images, spec.quality, **filter_flags(spec))
    assert np.array_equal(run_filter(images, spec.quality, weights=stock_blob(name), **filter_flags(spec)), stock)


@pytest.mark.pipeline_data
@pytest.mark.parametrize("name", ["rt_hdr_alb_nrm_small", "rt_hdr_alb_nrm", "rt_hdr_calb_cnrm_large"])
def test_oidn_runs_a_modified_network_as_torch_does(name, renders):
    """A perturbed network (what fine-tuning leaves), exported as TZA and run by OIDN at quality
    high, matches the torch forward of the same (fp32) weights."""
    spec = NETWORKS[name]
    model = from_weights(stock_weights(name))
    gen = torch.Generator().manual_seed(5)
    with torch.no_grad():
        for p in model.parameters():
            p.mul_(1 + 0.1 * torch.randn(p.shape, generator=gen))
    net = OIDNNetwork(spec, model)
    for buffers in renders:
        images = {slot: buffers[slot] for slot in spec.buffers}
        ours = net.denoise(**images)
        oidn = run_filter(images, "high", weights=write_tza(to_weights(model)), **filter_flags(spec))
        assert relmse(oidn, ours) <= PARITY, (name, relmse(oidn, ours))
        assert relmse(ours, run_filter(images, spec.quality, **filter_flags(spec))) > 1e-4  # not the stock network
