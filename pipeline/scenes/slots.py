"""Material slots in Mitsuba: one principled BSDF per slot whose base colour, roughness and
metallic are bitmap textures (constants are 2 x 2 bitmaps), so that any material family can
later be written in place through ``mi.traverse`` (texture data and ``to_uv`` change; a
different texture resolution is allowed). A slot whose base colour is a per-vertex primvar reads
it through a ``mesh_attribute`` texture (``vertex_color``) instead, and cannot be given a
material family. A slot with a normal map is wrapped in ``normalmap``, a two-sided slot in
``twosided``, a cut-out slot in ``mask`` (outermost); ``principled_prefix`` gives the traverse
prefix."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.scenes.converted import PrimvarColor, SlotMaterial, TextureRef
from pipeline.scenes.textures import load_texture

Texture = tuple[np.ndarray, np.ndarray]  # (H, W, C) float32 data, 3x3 to_uv matrix
IDENTITY = np.eye(3)
#: Mitsuba encoding of a flat tangent-space normal.
FLAT_NORMAL = (0.5, 0.5, 1.0)
#: Mesh attribute holding per-vertex base colours (``PrimvarColor`` slots).
COLOR_ATTRIBUTE = "vertex_color"


@dataclass(frozen=True, eq=False)
class SlotState:
    """Values written into one slot: textures (data, to_uv) for ``base_color`` (C = 3; None
    when it comes from the mesh's ``vertex_color``), ``roughness`` and ``metallic`` (C = 1),
    scalars, the normal map (C = 3, Mitsuba encoding) when the slot has one, and the mask's
    ``opacity`` (C = 1) when it is a cut-out (families leave the mask as the stage made it)."""

    base_color: Texture | None
    roughness: Texture
    metallic: Texture
    spec_trans: float = 0.0
    eta: float = 1.5
    clearcoat: float = 0.0
    clearcoat_gloss: float = 1.0
    normal: Texture | None = None
    opacity: Texture | None = None


def constant(value) -> Texture:
    """A 2 x 2 texture of ``value`` (a float or an RGB triple)."""
    v = np.atleast_1d(np.asarray(value, dtype=np.float32))
    return np.broadcast_to(v, (2, 2, len(v))).copy(), IDENTITY


def _texture(value, channels: int) -> Texture:
    if not isinstance(value, TextureRef):
        return constant(value)
    data = load_texture(value)
    if data.shape[-1] != channels:
        data = np.repeat(data, channels, axis=-1) if data.shape[-1] == 1 else data[..., :1]
    return np.ascontiguousarray(data, dtype=np.float32), np.asarray(value.uv_transform).reshape(3, 3)


def _normal_map(ref: TextureRef) -> Texture:
    """USD tangent normal (``scale * texel + bias`` in [-1, 1]; texels taken as already encoded
    when scale and bias are left at identity) -> Mitsuba encoding in [0, 1], green flipped
    because Mitsuba's v runs opposite to USD's t."""
    data, to_uv = _texture(ref, 3)
    if all(v == 1.0 for v in ref.scale) and all(v == 0.0 for v in ref.bias):
        data = 2.0 * data - 1.0
    data = data * np.array([1.0, -1.0, 1.0], np.float32)
    return np.ascontiguousarray(0.5 * data + 0.5, dtype=np.float32), to_uv


def _opacity(material: SlotMaterial) -> Texture:
    """The mask's opacity: a cut-out (0 or 1 per texel) when the slot has a threshold."""
    data, to_uv = _texture(material.opacity, 1)
    if material.opacity_threshold > 0.0:
        data = (data >= material.opacity_threshold).astype(np.float32)
    return np.clip(data, 0.0, 1.0), to_uv


def base_state(material: SlotMaterial) -> SlotState:
    """The slot as the stage authored it (texture files loaded)."""
    return SlotState(
        base_color=None if isinstance(material.base_color, PrimvarColor) else _texture(material.base_color, 3),
        roughness=_texture(material.roughness, 1), metallic=_texture(material.metallic, 1),
        spec_trans=material.spec_trans, eta=material.eta, clearcoat=material.clearcoat,
        clearcoat_gloss=material.clearcoat_gloss,
        normal=None if material.normal_map is None else _normal_map(material.normal_map),
        opacity=_opacity(material) if material.masked() else None)


def _wrapped_prefix(slot: str, material: SlotMaterial) -> str:
    """Traverse prefix of the BSDF inside the slot's mask and two-sided wrappers."""
    return slot + (".nested_bsdf" if material.masked() else "") + (".brdf_0" if material.two_sided else "")


def principled_prefix(slot: str, material: SlotMaterial) -> str:
    """Traverse prefix of the slot's principled BSDF."""
    return _wrapped_prefix(slot, material) + (".nested_bsdf" if material.normal_map is not None else "")


def _bitmap(texture: Texture) -> dict:
    import mitsuba as mi

    data, to_uv = texture
    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(data, dtype=np.float32)),
            "raw": True, "filter_type": "bilinear", "wrap_mode": "repeat",
            "to_uv": mi.ScalarAffineTransform3f(mi.ScalarMatrix3f(to_uv))}


def slot_bsdf(material: SlotMaterial, state: SlotState) -> dict:
    """Mitsuba BSDF dict of a slot in ``state``."""
    base = ({"type": "mesh_attribute", "name": COLOR_ATTRIBUTE} if state.base_color is None
            else _bitmap(state.base_color))
    bsdf: dict = {"type": "principled", "base_color": base,
                  "roughness": _bitmap(state.roughness), "metallic": _bitmap(state.metallic),
                  "spec_trans": state.spec_trans, "eta": state.eta, "clearcoat": state.clearcoat,
                  "clearcoat_gloss": state.clearcoat_gloss}
    if material.normal_map is not None:
        bsdf = {"type": "normalmap", "normalmap": _bitmap(state.normal), "bsdf": bsdf}
    if material.two_sided:
        bsdf = {"type": "twosided", "bsdf": bsdf}
    if state.opacity is not None:
        bsdf = {"type": "mask", "opacity": _bitmap(state.opacity), "bsdf": bsdf}
    return bsdf


def write_slot(params, slot: str, material: SlotMaterial, state: SlotState) -> None:
    """Write ``state`` into the slot's traverse parameters (the caller calls ``update``). A
    normal-mapped slot given no normal map gets a flat one; the mask is left as it is."""
    import mitsuba as mi

    prefix = principled_prefix(slot, material)
    textures = {"roughness": state.roughness, "metallic": state.metallic}
    if state.base_color is not None:
        textures["base_color"] = state.base_color
    if material.normal_map is not None:
        normal = state.normal if state.normal is not None else constant(FLAT_NORMAL)
        textures[f"{_wrapped_prefix(slot, material)}.normalmap"] = normal
    for name, (data, to_uv) in textures.items():
        key = name if "." in name else f"{prefix}.{name}"
        params[f"{key}.data"] = mi.TensorXf(np.ascontiguousarray(data, dtype=np.float32))
        params[f"{key}.to_uv"] = mi.ScalarAffineTransform3f(mi.ScalarMatrix3f(to_uv))
    for name in ("spec_trans", "clearcoat", "clearcoat_gloss"):
        params[f"{prefix}.{name}.value"] = float(getattr(state, name))
    params[f"{prefix}.eta"] = float(state.eta)


def read_slot(params, slot: str, material: SlotMaterial) -> SlotState:
    """The state a slot holds now, read back from its traverse parameters (numpy copies): what
    ``write_slot`` restores it to after a material family has replaced it."""
    prefix = principled_prefix(slot, material)

    def texture(key: str) -> Texture:
        return np.array(params[f"{key}.data"], dtype=np.float32), np.array(params[f"{key}.to_uv"].matrix,
                                                                             dtype=float)

    return SlotState(
        base_color=None if isinstance(material.base_color, PrimvarColor) else texture(f"{prefix}.base_color"),
        roughness=texture(f"{prefix}.roughness"), metallic=texture(f"{prefix}.metallic"),
        spec_trans=float(params[f"{prefix}.spec_trans.value"][0]), eta=float(params[f"{prefix}.eta"][0]),
        clearcoat=float(params[f"{prefix}.clearcoat.value"][0]),
        clearcoat_gloss=float(params[f"{prefix}.clearcoat_gloss.value"][0]),
        normal=(texture(f"{_wrapped_prefix(slot, material)}.normalmap") if material.normal_map is not None else None))
