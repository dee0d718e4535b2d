"""Cost of item verification in the dataset store: write and read of one 128x128 item with and
without it.

Ours: ``DatasetStore.write_item`` (CRC-32C of each decoded array into the item's attributes, plus
zarr's crc32c codec on every chunk) and ``DatasetStore.read_item`` (every chunk's CRC checked by
zarr, every array's shape and checksum by the store); also ``verify_item`` (what `mcdp inspect
--verify` and a re-run do per item). Baseline: the same arrays, chunks and Blosc settings written
and read with plain zarr, unchecked (the store before verification). The item is real: rendered
by the pipeline (ladder 1..32 spp per half, a 64-spp path-traced reference). Rounds alternate
ours/baseline; medians are reported.

    .venv/bin/python benchmarks/store_verify.py [--quick]
Last stdout line: {"write_ratio", "read_ratio", "ours_write_ms", "baseline_write_ms", ...}
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _render_item(tmp: Path, size: int) -> tuple[dict, object, dict]:
    """(packed halves, reference, attrs) of one item the pipeline renders at ``size`` px."""
    import zarr

    from pipeline.dataset import build_dataset
    from pipeline.store import DatasetStore
    from schemas.io import load

    cfg = load(Path(__file__).resolve().parents[1] / "configs" / "quickstart.yaml")
    cfg.dataset.render.width = cfg.dataset.render.height = size
    cfg.dataset.render.spp_ladder = [1, 2, 4, 8, 16, 32]
    cfg.dataset.render.reference_spp = 64
    cfg.dataset.render.reference = cfg.dataset.render.reference.model_copy(
        update={"kind": "path_traced", "rel_mse_threshold": None})
    entry = cfg.dataset.spaces[0]
    cfg.dataset.spaces = [entry.model_copy(update={"train_count": 1, "validation_count": 0, "test_count": 0})]
    path = build_dataset(str(tmp / "rendered.zarr"), cfg.dataset)
    group = zarr.open_group(path, path="items/000000", mode="r")
    arrays = {name: group[name][...] for name in ("A", "B", "reference")}
    return {h: arrays[h] for h in "AB"}, arrays["reference"], DatasetStore(path).item_attrs(0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds")
    ap.add_argument("--size", type=int, default=128, help="image side in pixels")
    args = ap.parse_args()
    rounds = 5 if args.quick else 21

    import numpy as np
    import zarr
    from zarr.codecs import BloscCodec

    from pipeline.store import DatasetStore, unpack_half
    from pipeline.store.layout import _ARRAY_CONFIG, LAYOUT_VERSION

    blosc = (BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"),)
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        halves, reference, attrs = _render_item(tmp, args.size)
        attrs = {k: v for k, v in attrs.items() if k not in ("checksums", "status")}
        ours_store = DatasetStore.create(str(tmp / "ours.zarr"), {"fingerprint": attrs["fingerprint"]})
        base_path = str(tmp / "base.zarr")
        zarr.open_group(base_path, mode="w", attributes={"format": "mcdp-dataset/1",
                                                         "layout_version": LAYOUT_VERSION})

        def base_write() -> None:
            group = zarr.open_group(base_path, path="items/000000", mode="w")
            for name, data in {**halves, "reference": reference}.items():
                chunks = (1, *data.shape[1:]) if data.ndim == 4 else data.shape
                group.create_array(name, data=np.ascontiguousarray(data, dtype=np.float32), chunks=chunks,
                                   compressors=blosc, overwrite=True, config=_ARRAY_CONFIG)
            group.update_attributes({**attrs, "status": "complete"})

        def base_read() -> None:
            group = zarr.open_group(base_path, path="items/000000", mode="r")
            dict(group.attrs)
            [unpack_half(np.asarray(group[h][...])) for h in "AB"]
            np.asarray(group["reference"][...])

        cases = {
            "write": (lambda: ours_store.write_item(0, halves, reference, attrs), base_write),
            "read": (lambda: ours_store.read_item(0), base_read),
            "verify": (lambda: ours_store.verify_item(0), base_read),
        }
        times: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in cases}
        for k in ("write", "read", "verify"):  # warm-up, and the stores filled
            for f in cases[k]:
                f()
        assert ours_store.verify_item(0) is None
        for _ in range(rounds):
            for k, (ours, base) in cases.items():
                for f, out in ((ours, times[k][0]), (base, times[k][1])):
                    t = time.perf_counter()
                    f()
                    out.append(time.perf_counter() - t)
        mb = sum(a.nbytes for a in (*halves.values(), reference)) / 1e6
    med = {k: (statistics.median(o) * 1e3, statistics.median(b) * 1e3) for k, (o, b) in times.items()}
    for k, (o, b) in med.items():
        print(f"{k:7s} ours {o:7.2f} ms  baseline {b:7.2f} ms  ratio {o / b:.3f}", file=sys.stderr)
    print(json.dumps({"size": args.size, "item_mb": round(mb, 2), "rounds": rounds,
                      "write_ratio": round(med["write"][0] / med["write"][1], 3),
                      "read_ratio": round(med["read"][0] / med["read"][1], 3),
                      "verify_ratio": round(med["verify"][0] / med["verify"][1], 3),
                      **{f"{side}_{k}_ms": round(med[k][i], 2) for k in med for i, side in enumerate(("ours",
                                                                                                     "baseline"))}}))


if __name__ == "__main__":
    main()
