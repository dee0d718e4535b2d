"""The items of a split that a stage reads (patches: training items; training: validation items),
each checked before use: a planned item that is missing, damaged or incomplete stops the stage
with the items and reasons named, never a silent skip (a re-run of the dataset re-renders them)."""
from __future__ import annotations

from pipeline.dataset.plan import planned_splits
from pipeline.store import DatasetStore, StoreError
from schemas.run import Split

_RERUN = ("a re-run of the dataset (`mcdp run CONFIG --until dataset` or `python -m pipeline.dataset CONFIG STORE`) "
          "re-renders them")


def sound_items(store: DatasetStore, split: Split) -> list[int]:
    """Indices of every ``split`` item the store's spaces plan (a store without space records:
    its complete ones), each complete with sound attributes (its arrays are verified when
    read); StoreError naming each item that is not."""
    planned = [i for i, s in planned_splits(store.attrs).items() if s == split]
    if not planned:
        return store.complete_items(split)
    problems = {i: store.verify_item(i, deep=False) for i in planned}
    for i, problem in problems.items():
        found = (store.item_attrs(i) or {}).get("split")
        if problem is None and found != split:
            problems[i] = f"its split is {found!r}, the store's spaces plan {split!r}"
    bad = {i: p for i, p in problems.items() if p is not None}
    if bad:
        listed = "; ".join(f"item {i}: {p}" for i, p in sorted(bad.items())[:5])
        more = f" and {len(bad) - 5} more" if len(bad) > 5 else ""
        raise StoreError(f"{store.path!r}: {len(bad)} of its {len(planned)} {split} items cannot be read ({listed}"
                         f"{more}); {_RERUN}")
    return planned
