"""Contact sheets of sampled perturbations: each item pruned, rendered at low spp with a path
tracer, tone-mapped (sRGB, exposure 1) and captioned."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from pipeline.core import progress
from pipeline.core.tonemap import to_srgb8
from pipeline.render.pruning import sample_valid_perturbation
from schemas.perturbation import Perturbation, PruningRecord
from schemas.spec import PerturbationSpace

CAPTION_HEIGHT = 24  # pixels of caption (two lines) under each tile
PATH_TRACER = {"type": "path", "max_depth": 8}


@dataclass(frozen=True, eq=False)
class PreviewItem:
    """One sampled item: its perturbation, pruning record and linear image (H, W, 3)."""

    perturbation: Perturbation
    record: PruningRecord
    image: np.ndarray


def render_previews(space: PerturbationSpace, count: int, width: int, spp: int) -> list[PreviewItem]:
    """Items 0..count-1 of ``space``: pruned, then rendered ``width`` pixels wide (the stage
    camera's aspect) at ``spp`` with the render seed of each perturbation; a ``preview`` progress
    event after each."""
    import mitsuba as mi

    from pipeline.scenes import build_scene, load_space_scene

    conv = load_space_scene(space)
    aspect = conv.camera.aspect if conv.camera else 1.0
    scene = build_scene(conv, width, max(1, round(width / aspect)), PATH_TRACER)
    items = []
    progress.emit("preview", 0, count)
    for index in range(count):
        p, record = sample_valid_perturbation(space, index, scene)
        image = np.array(mi.render(scene, spp=spp, seed=p.seed))[..., :3]
        items.append(PreviewItem(p, record, image))
        progress.emit("preview", index + 1, count)
    return items


def caption(p: Perturbation, record: PruningRecord) -> tuple[str, str]:
    """Two caption lines: index, camera box, fov, roll, attempts; then slot families."""
    cam = p.camera
    first = f"#{p.index} box{cam.box} fov{cam.fov_deg:.0f} roll{cam.roll_deg:+.0f} try{record.attempts}"
    families = " ".join(f"{slot[:6]}:{m.family[:4]}" for slot, m in sorted(p.materials.items()))
    env = f"env:{p.environment.family} " if p.environment is not None else ""
    return first, env + families


def contact_sheet(items: list[PreviewItem], columns: int = 4) -> np.ndarray:
    """(rows * (H + CAPTION_HEIGHT), columns * W, 3) uint8 sheet of the tone-mapped previews,
    each captioned."""
    h, w = items[0].image.shape[:2]
    rows = -(-len(items) // columns)
    sheet = Image.new("RGB", (columns * w, rows * (h + CAPTION_HEIGHT)), (24, 24, 24))
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default()
    for k, item in enumerate(items):
        x, y = (k % columns) * w, (k // columns) * (h + CAPTION_HEIGHT)
        sheet.paste(Image.fromarray(to_srgb8(item.image)), (x, y))
        for line, text in enumerate(caption(item.perturbation, item.record)):
            while text and draw.textlength(text, font=font) > w - 4:
                text = text[:-1]
            draw.text((x + 2, y + h + 1 + 11 * line), text, fill=(230, 230, 230), font=font)
    return np.asarray(sheet)


def pruning_totals(records: list[PruningRecord]) -> dict:
    """Attempts and rejections by reason over ``records``."""
    rejections: Counter[str] = Counter()
    for r in records:
        rejections.update(r.rejections)
    return {"items": len(records), "attempts": sum(r.attempts for r in records),
            "rejections": dict(sorted(rejections.items()))}
