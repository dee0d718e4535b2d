"""Conversion report of a converted stage (plain JSON-ready dict): what was converted, what was
approximated or skipped, and why; the scene bounds in metres, cameras, lights, material slots
and variant sets (with their selections), for designing a perturbation space."""
from __future__ import annotations

from pipeline.scenes.converted import (
    ConvertedScene,
    EnvironmentData,
    InstancesData,
    MeshData,
    PrimvarColor,
    ShapeGroupData,
    SlotMaterial,
    TextureRef,
)
from pipeline.scenes.framing import scene_bounds


def _slot(material: SlotMaterial) -> dict:
    textures = [name for name in ("base_color", "roughness", "metallic", "normal_map", "opacity", "emission")
                if isinstance(getattr(material, name), TextureRef)]
    return {"source": material.source, "textures": textures, "two_sided": material.two_sided,
            "transmission": material.spec_trans, "emissive": material.emission is not None,
            "cutout": material.masked(), "vertex_colors": isinstance(material.base_color, PrimvarColor)}


def conversion_report(conv: ConvertedScene) -> dict:
    """Counts, slots, lights, camera(s), instancing, unsupported prims and warnings."""
    meshes = [v for v in conv.scene_dict.values() if isinstance(v, MeshData)]
    instances = [v for v in conv.scene_dict.values() if isinstance(v, InstancesData)]
    groups = [v for v in conv.scene_dict.values() if isinstance(v, ShapeGroupData)]
    lights = {prim: ("environment" if isinstance(conv.scene_dict[key], EnvironmentData)
                     else conv.scene_dict[key]["type"]) for prim, key in sorted(conv.light_keys().items())}
    cam = conv.camera
    bounds = scene_bounds(conv)
    return {
        "up_axis": conv.up_axis, "meters_per_unit": conv.meters_per_unit,
        "converted": dict(sorted(conv.counts.items())),
        "slots": {slot: _slot(conv.scene_dict[slot]) for slot in conv.slots},
        "meshes": len(meshes), "triangles": int(sum(len(m.faces) for m in meshes)),
        "shape_groups": len(groups), "instances": int(sum(len(i.to_worlds) for i in instances)),
        "lights": lights,
        "camera": None if cam is None else {"origin": list(cam.origin), "target": list(cam.target),
                                            "fov_deg": cam.fov_deg, "aspect": cam.aspect},
        "cameras": conv.cameras, "unsupported": dict(sorted(conv.unsupported.items())),
        "bounds_m": None if bounds is None else {"min": [round(float(v), 4) for v in bounds[0]],
                                                 "max": [round(float(v), 4) for v in bounds[1]],
                                                 "size": [round(float(v), 4) for v in bounds[1] - bounds[0]]},
        "variant_sets": conv.variant_sets, "stage": conv.stage_record,
        "warnings": list(conv.warnings),
    }
