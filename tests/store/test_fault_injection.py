"""Fault injection on a real store: a random chunk of a random complete item is corrupted, 20
times; each time `mcdp inspect --verify` names that item, and a re-run of the dataset
(`python -m pipeline.dataset CONFIG STORE`, run in this process) re-renders it to a store equal,
bit for bit, to the uninterrupted one."""
import json
import logging
import random
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipeline.dataset.__main__ import main as dataset_main
from services.cli import app
from tests.flows.store_compare import assert_same_items

ROUNDS = 20


def _chunks(store: Path) -> dict[str, bytes]:
    """Every chunk file of every item (relative path -> bytes)."""
    return {str(p.relative_to(store)): p.read_bytes() for p in sorted(store.glob("items/*/*/c/**/*")) if p.is_file()}


def _corrupt(rng: random.Random, chunk: Path, donors: list[Path]) -> str:
    data = chunk.read_bytes()
    kind = rng.choice(["flip", "truncate", "delete", "random", "zero", "swap"])
    if kind == "flip":
        at = rng.randrange(len(data))
        chunk.write_bytes(data[:at] + bytes([data[at] ^ (1 << rng.randrange(8))]) + data[at + 1:])
    elif kind == "truncate":
        chunk.write_bytes(data[:rng.randrange(len(data))])
    elif kind == "delete":
        chunk.unlink()
    elif kind == "random":
        chunk.write_bytes(rng.randbytes(len(data)))
    elif kind == "zero":
        chunk.write_bytes(bytes(len(data)))
    else:  # a valid chunk, but another one
        chunk.write_bytes(rng.choice([d for d in donors if d.read_bytes() != data]).read_bytes())
    return kind


@pytest.mark.pipeline_data
def test_corrupted_chunks_are_found_and_rerendered_bit_for_bit(tiny_run_config, tiny_store, tmp_path, caplog):
    store = tmp_path / "dataset.zarr"
    shutil.copytree(tiny_store, store)
    config = tmp_path / "run.json"
    config.write_text(tiny_run_config.model_dump_json())
    reference_chunks = _chunks(store)
    rng = random.Random(17)
    runner = CliRunner()
    for round_ in range(ROUNDS):
        chunk = store / rng.choice(sorted(reference_chunks))
        item = int(chunk.relative_to(store / "items").parts[0])
        donors = [p for p in store.glob(f"items/*/{chunk.relative_to(store / 'items').parts[1]}/c/**/*")
                  if p.is_file() and p != chunk]
        kind = _corrupt(rng, chunk, donors)
        what = f"round {round_}: {kind} {chunk.relative_to(store)}"

        res = runner.invoke(app, ["inspect", "--verify", str(store)])
        assert res.exit_code == 1, f"{what}: {res.output}"
        assert list(json.loads(res.stdout.strip().splitlines()[-1])["bad"]) == [str(item)], what

        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="pipeline.dataset.build"):
            assert dataset_main([str(config), str(store)]) == 0
        assert f"item {item} fails verification" in caplog.text, what
        assert_same_items(str(store), tiny_store)
        assert _chunks(store) == reference_chunks, what
    res = runner.invoke(app, ["inspect", "--verify", str(store)])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1])["bad"] == {}


@pytest.mark.pipeline_data
def test_broken_metadata_marks_items_bad_and_a_rerun_repairs_the_store(tiny_run_config, tiny_store, tmp_path):
    store = tmp_path / "dataset.zarr"
    shutil.copytree(tiny_store, store)
    config = tmp_path / "run.json"
    config.write_text(tiny_run_config.model_dump_json())
    (store / "items" / "000000" / "zarr.json").write_text("")
    item1 = json.loads((store / "items" / "000001" / "zarr.json").read_text())
    item1["attributes"]["nonfinite"] = "lots"
    (store / "items" / "000001" / "zarr.json").write_text(json.dumps(item1))
    shutil.rmtree(store / "items" / "000002" / "reference")
    item3 = json.loads((store / "items" / "000003" / "zarr.json").read_text())
    (store / "items" / "000003" / "zarr.json").write_text(json.dumps({**item3, "attributes": {}}))
    (store / "items" / "000004" / "zarr.json").unlink()
    (store / "items" / "stray").mkdir()
    (store / "items" / "stray" / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group"}))
    (store / "items" / "zarr.json").unlink()
    runner = CliRunner()
    res = runner.invoke(app, ["inspect", "--items", "--verify", str(store)])
    assert res.exit_code == 1, res.output
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert sorted(out["bad"]) == ["0", "1", "2", "3", "4"] and out["complete"] == 1  # 2's metadata is sound
    assert "items/zarr.json is missing" in res.output and "ignored: stray" in res.output
    assert "attribute nonfinite" in out["bad"]["1"] and "reference is missing" in out["bad"]["2"]
    assert "no attributes" in out["bad"]["3"] and "zarr.json is missing" in out["bad"]["4"]
    res = runner.invoke(app, ["export", str(store), "--item", "2", "--out", str(tmp_path / "exr")])
    assert res.exit_code == 2 and "item 2 of" in res.output and "re-renders it" in res.output, res.output
    assert not (tmp_path / "exr").exists()

    (store / "zarr.json").unlink()
    res = runner.invoke(app, ["inspect", str(store)])
    assert res.exit_code == 2 and "repairs it from them" in res.output, res.output
    assert dataset_main([str(config), str(store)]) == 0
    assert_same_items(str(store), tiny_store)
    res = runner.invoke(app, ["inspect", "--verify", str(store)])
    assert res.exit_code == 0, res.output
    assert (store / "items" / "stray" / "zarr.json").is_file()  # not ours: left alone
