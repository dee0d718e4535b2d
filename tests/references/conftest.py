"""Living-room perturbation spaces whose every material is of one family."""
from __future__ import annotations

from tests.conftest import REPO


def living_room_space(family: str, roughness: float):
    """The built-in living room's space with all material slots ``family`` at ``roughness``."""
    from schemas.io import load_document, parse
    from schemas.spec import PerturbationSpace

    doc = load_document(REPO / "configs" / "perturbations" / "living_room.yaml")
    doc["materials"] = {slot: {"choices": [{"family": family, "roughness": {"min": roughness, "max": roughness}}]}
                        for slot in doc["materials"]}
    return parse(doc, "living_room_" + family, PerturbationSpace)
