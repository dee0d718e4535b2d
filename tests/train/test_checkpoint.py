"""Checkpoint integrity: a digest of the whole content in the file and in a shipped model's
card; 200 randomly damaged files are each refused with a CheckpointError or load unchanged
(never another exception, never altered weights); a version-3 file without a digest still loads."""
import json
import logging
import random
import shutil

import pytest
import torch

from pipeline.core.digest import content_digest
from pipeline.train.checkpoint import DIGEST_KEY, CheckpointError, load_denoiser, read_checkpoint, save_checkpoint
from pipeline.train.model import DenoisingNet
from pipeline.train.shipped import card_path, shipped_model
from tests.train.helpers import CONFIGS, randomize

MUTATED_FILES = 200


@pytest.fixture(scope="module")
def small_checkpoint(tmp_path_factory) -> str:
    cfg = CONFIGS["kernel"]
    path = str(tmp_path_factory.mktemp("ckpt") / "model.pt")
    save_checkpoint(path, randomize(DenoisingNet(cfg), std=0.1), cfg, steps=3, extra={"note": "fuzz"})
    return path


def _mutate(raw: bytes, rng: random.Random) -> bytes:
    data = bytearray(raw)
    kind = rng.choice(["bytes", "bytes", "truncate", "zero_run", "swap", "insert"])
    if kind == "bytes":
        for _ in range(rng.randint(1, 20)):
            data[rng.randrange(len(data))] = rng.randrange(256)
    elif kind == "truncate":
        del data[rng.randrange(len(data)):]
    elif kind == "zero_run":
        start = rng.randrange(len(data))
        data[start:start + rng.randint(1, 512)] = bytes(min(len(data) - start, rng.randint(1, 512)))
    elif kind == "swap":
        a, b, n = rng.randrange(len(data)), rng.randrange(len(data)), rng.randint(1, 256)
        data[a:a + n], data[b:b + n] = data[b:b + n], data[a:a + n]
    else:
        at = rng.randrange(len(data))
        data[at:at] = rng.randbytes(rng.randint(1, 64))
    return bytes(data)


def test_damaged_checkpoints_are_refused_or_load_unchanged(small_checkpoint, tmp_path):
    original = read_checkpoint(small_checkpoint)
    raw = open(small_checkpoint, "rb").read()
    rng = random.Random(26)
    refused = unchanged = 0
    for n in range(MUTATED_FILES):
        path = tmp_path / f"m{n}.pt"
        damaged = _mutate(raw, rng)
        path.write_bytes(damaged)
        try:
            ckpt = read_checkpoint(str(path))
        except CheckpointError as exc:
            message = str(exc)
            assert message.startswith(str(path)) and "\n" not in message, message
            refused += 1
            continue
        assert ckpt[DIGEST_KEY] == original[DIGEST_KEY]
        assert ckpt["state_dict"].keys() == original["state_dict"].keys()
        assert all(torch.equal(ckpt["state_dict"][k], v) for k, v in original["state_dict"].items()), n
        unchanged += 1
    assert refused + unchanged == MUTATED_FILES and refused > 0.9 * MUTATED_FILES


def test_the_digest_covers_every_tensor_and_value():
    base = {"w": torch.ones(2, 3), "cfg": {"a": 1, "b": [1.5, "x"]}, "n": torch.tensor(3, dtype=torch.int64)}
    digest = content_digest(base)
    changes = [{"w": torch.ones(3, 2)}, {"w": torch.ones(2, 3, dtype=torch.float64)},
               {"cfg": {"a": 2, "b": [1.5, "x"]}}, {"cfg": {"a": 1, "b": [1.5, "y"]}}, {"n": torch.tensor(4)},
               {"extra": None}]
    w = torch.ones(2, 3)
    w[1, 2] = 1.0000001
    changes.append({"w": w})
    for change in changes:
        assert content_digest({**base, **change}) != digest, change
    assert content_digest(dict(reversed(list(base.items())))) == digest  # key order does not matter
    with pytest.raises(TypeError, match="has no digest"):
        content_digest({"x": object()})


def test_a_card_naming_another_digest_is_refused(tmp_path):
    model = tmp_path / "library-full.pt"
    shutil.copyfile(shipped_model("full"), model)
    card = json.loads(card_path(shipped_model("full")).read_text())
    assert card[DIGEST_KEY] == read_checkpoint(str(model))[DIGEST_KEY]
    card_path(model).write_text(json.dumps({**card, DIGEST_KEY: "0" * 64}))
    with pytest.raises(CheckpointError, match="does not match the digest of its card library-full.json"):
        load_denoiser(str(model))


def test_a_version_3_checkpoint_without_a_digest_loads_with_a_warning(small_checkpoint, tmp_path, caplog):
    ckpt = torch.load(small_checkpoint, weights_only=True)
    legacy = {**{k: v for k, v in ckpt.items() if k != DIGEST_KEY}, "version": 3}
    torch.save(legacy, tmp_path / "old.pt")
    with caplog.at_level(logging.WARNING):
        loaded = read_checkpoint(str(tmp_path / "old.pt"))
    assert "without a digest" in caplog.text and loaded["steps"] == 3
    torch.save({**legacy, "version": 4}, tmp_path / "v4.pt")  # version 4 must carry its digest
    with pytest.raises(CheckpointError, match="does not match its digest"):
        read_checkpoint(str(tmp_path / "v4.pt"))
