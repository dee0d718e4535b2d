"""OIDN-family checkpoints: saved and loaded whole (prefilters, notice, digest); damage refused."""
import pytest
import torch

from pipeline.oidn.checkpoint import (
    NOTICE,
    OIDNCheckpointError,
    is_oidn_checkpoint,
    load_oidn_network,
    read_oidn_checkpoint,
    save_oidn_checkpoint,
)
from pipeline.oidn.denoiser import OIDNNetwork


def test_round_trip_keeps_network_prefilters_and_notice(tmp_path):
    net = OIDNNetwork.stock("rt_hdr_calb_cnrm", prefilter=True)
    save_oidn_checkpoint(tmp_path / "m.pt", net, steps=3, extra={"loss": "l1"})
    ckpt = read_oidn_checkpoint(tmp_path / "m.pt")
    assert ckpt["network"] == "rt_hdr_calb_cnrm" and ckpt["notice"] == NOTICE and ckpt["steps"] == 3
    back = load_oidn_network(tmp_path / "m.pt")
    assert set(back.prefilters) == {"albedo", "normal"} and back.prefilters["normal"].spec.name == "rt_nrm"
    assert all(torch.equal(a, b) for a, b in zip(net.state_dict().values(), back.state_dict().values()))
    assert is_oidn_checkpoint(tmp_path / "m.pt")


def test_damaged_or_foreign_checkpoints_are_refused(tmp_path):
    save_oidn_checkpoint(tmp_path / "m.pt", OIDNNetwork.stock("rt_hdr_small"))
    ckpt = torch.load(tmp_path / "m.pt", weights_only=True)
    ckpt["weights"]["dec_conv0.bias"] += 1
    torch.save(ckpt, tmp_path / "tampered.pt")
    torch.save({"version": 4, "state_dict": {}}, tmp_path / "kpcn.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    for name, needle in [("tampered.pt", "digest"), ("kpcn.pt", "not an OIDN-family"), ("junk.pt", "not a torch")]:
        with pytest.raises(OIDNCheckpointError, match=needle):
            read_oidn_checkpoint(tmp_path / name)
    assert not is_oidn_checkpoint(tmp_path / "kpcn.pt") and not is_oidn_checkpoint(tmp_path / "junk.pt")


def test_models_folder_carries_the_notice():
    from tests.conftest import REPO

    assert NOTICE in (REPO / "models" / "NOTICE").read_text()
