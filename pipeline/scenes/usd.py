"""USD stage -> ``ConvertedScene`` (Mitsuba world: metres, Y up, column-vector matrices).

Handled: Mesh (GeomSubset material bindings, any polygons, normals, UVs and colour primvars;
catmullClark / loop subdivision refined by ``subdivision``; UsdSkel skinning posed at the time
code by ``usd_skel``) and the gprims of ``usd_gprim``; native instances (flattened through
instance proxies) and PointInstancer (Mitsuba shape groups and instances); Camera; the lights of
``usd_light``; UsdPreviewSurface and MaterialX materials (``usd_material``), displayColor when
no material is bound. Invisible prims and purposes not asked for are skipped; every other prim
type is listed in ``unsupported`` and in the warnings together with what was skipped.

Slot names are stable: a material's prim name, shared by every copy of the same material (a
referenced asset's material used by many references is one slot); materials that share a name
but differ are named by their full prim path instead. An upAxis other than Y or Z, and
non-finite transforms, points or normals, are errors naming the stage or prim."""
from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdShade

from pipeline.scenes.converted import (
    ConvertedScene,
    EnvironmentData,
    InstancesData,
    MeshData,
    PrimvarColor,
    SceneCamera,
    ShapeGroupData,
    SlotMaterial,
)
from pipeline.scenes.errors import SceneError
from pipeline.scenes.subdivision import SCHEMES, refine, refined_faces
from pipeline.scenes.usd_gprim import GPRIM_TYPES, gprim_polygons
from pipeline.scenes.usd_light import LIGHT_TYPES, LightReader
from pipeline.scenes.usd_material import convert_material, default_material
from pipeline.scenes.usd_mesh import finite, mesh_polygons, split_by_slot, triangulate
from pipeline.scenes.usd_skel import SKEL_TYPES, skinned_meshes
from pipeline.scenes.usd_stage import stage_time
from schemas.spec import StageOptions

#: Prim types whose subtree is converted without comment (shading networks are read through
#: material bindings; untyped prims are plain namespace).
_CONTAINERS = {"", "Xform", "Scope", "GeomSubset", "SkelRoot"}
_SHADING = {"Material", "Shader", "NodeGraph"}
#: Names that a slot or shape must not take in the Mitsuba scene dict.
_RESERVED = {"type", "sensor", "integrator", "default_sky"}
#: Slot of geometry without a bound material and without displayColor.
UNBOUND_SLOT = "unbound"
#: Slot of meshes coloured per vertex by an unbound displayColor.
DISPLAY_COLOR_SLOT = "displayColor"


def axis_matrix(up_axis: str, meters_per_unit: float) -> np.ndarray:
    """4x4 map from stage coordinates to Mitsuba world (metres, Y up): Z-up (x, y, z) ->
    (x, z, -y), then scaling by ``meters_per_unit``."""
    m = np.eye(4)
    if up_axis == UsdGeom.Tokens.z:
        m[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    m[:3, :3] *= meters_per_unit
    return m


def _key(path) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", str(path).strip("/"))


def _gf(matrix) -> np.ndarray:
    """Gf (row-vector) matrix -> numpy column-vector matrix."""
    return np.array(matrix, dtype=float).T


def stage_axes(stage: Usd.Stage) -> tuple[str, float]:
    """(upAxis, metersPerUnit) of a stage; SceneError for an upAxis other than Y or Z or a
    metersPerUnit that is not a positive finite number."""
    layer = stage.GetRootLayer().identifier
    authored = stage.GetMetadata("upAxis") if stage.HasAuthoredMetadata("upAxis") else "Y"
    if authored not in (UsdGeom.Tokens.y, UsdGeom.Tokens.z):
        raise SceneError(f"{layer}: upAxis {authored!r} is not valid (USD allows \"Y\" or \"Z\"); "
                         "fix the stage's upAxis metadata")
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not (math.isfinite(mpu) and mpu > 0.0):
        raise SceneError(f"{layer}: metersPerUnit {mpu} is not a positive number; fix the stage's metadata")
    return str(authored), mpu


class _Converter:
    def __init__(self, stage: Usd.Stage, options: StageOptions, warnings: list[str]):
        self.stage, self.options = stage, options
        self.time = stage_time(stage, options.time_code)
        self.up_axis, self.mpu = stage_axes(stage)
        self.axes = axis_matrix(self.up_axis, self.mpu)
        self.xforms = UsdGeom.XformCache(self.time)
        self.warnings = warnings
        self.lights = LightReader(self.time, self.up_axis, self.warnings, options.max_texture_size)
        self.skinned = skinned_meshes(stage, self.time, self.xforms, self.warnings)
        self.names = set(_RESERVED)
        # Slots are keyed by a provisional id (the material's path, or display_*/unbound) until
        # ``finish`` names them.
        self.materials: dict[str, SlotMaterial] = {}
        self.preferred: dict[str, str] = {}
        self.material_slot: dict[str, str | None] = {}  # None: no usable surface
        self.slot_uv: dict[str, str | None] = {}
        self.groups: dict[str, ShapeGroupData] = {}
        self.shapes: dict = {}
        self.emitters: dict = {}
        self.sources: dict[str, str] = {}
        self.pivots: dict[str, tuple[float, float, float]] = {}
        self.cameras: list[str] = []
        self.camera: SceneCamera | None = None
        self.camera_path: str | None = None
        self.unsupported: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.subdivision: dict[str, list[str]] = {"refined": [], "lowered": [], "cage": []}
        self.two_sided: set[str] = set()
        self.variant_sets: dict[str, dict[str, dict]] = {}

    def unique(self, name: str) -> str:
        base, i = name, 1
        while name in self.names:
            name, i = f"{base}_{i}", i + 1
        self.names.add(name)
        return name

    def world(self, prim: Usd.Prim) -> np.ndarray:
        """4x4 column-vector local -> Mitsuba world matrix; SceneError when not finite."""
        return self.axes @ finite(_gf(self.xforms.GetLocalToWorldTransform(prim)), "transform entries",
                                  f"{prim.GetTypeName()} {prim.GetPath()}")

    def count(self, kind: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1

    # -- materials --------------------------------------------------------------------------
    def _new_slot(self, slot_id: str, name: str, material: SlotMaterial, uv: str | None = None) -> str:
        self.materials[slot_id] = material
        self.preferred[slot_id] = name
        self.slot_uv[slot_id] = uv
        return slot_id

    def _display_slot(self, prim: Usd.Prim) -> str:
        primvar = UsdGeom.Gprim(prim).GetDisplayColorPrimvar()
        colors = primvar.ComputeFlattened(self.time) if primvar and primvar.HasAuthoredValue() else None
        if colors is None or len(colors) == 0:
            if UNBOUND_SLOT not in self.material_slot:
                self.warnings.append(f"geometry without a bound material or displayColor (first: "
                                     f"{prim.GetPath()}) uses slot {UNBOUND_SLOT!r} (grey)")
                self.material_slot[UNBOUND_SLOT] = self._new_slot(UNBOUND_SLOT, UNBOUND_SLOT, default_material())
            return self.material_slot[UNBOUND_SLOT]
        values = finite(np.asarray(colors, dtype=float).reshape(-1, 3), "displayColor values", prim.GetPath())
        rgb = np.clip(values.mean(axis=0), 0.0, 1.0)
        if len(values) > 1 and prim.GetTypeName() == "Mesh":
            if DISPLAY_COLOR_SLOT not in self.material_slot:
                material = replace(default_material(source="displayColor"),
                                   base_color=PrimvarColor("displayColor", tuple(float(c) for c in rgb)))
                self.material_slot[DISPLAY_COLOR_SLOT] = self._new_slot(DISPLAY_COLOR_SLOT, DISPLAY_COLOR_SLOT,
                                                                        material)
            return self.material_slot[DISPLAY_COLOR_SLOT]
        if len(values) > 1:
            self.warnings.append(f"{prim.GetPath()}: {primvar.GetInterpolation()} displayColor of a "
                                 f"{prim.GetTypeName()} averaged to one colour")
        name = "display_" + "".join(f"{int(round(c * 255)):02x}" for c in rgb)
        if name not in self.material_slot:
            self.material_slot[name] = self._new_slot(name, name, default_material(rgb, "displayColor"))
        return self.material_slot[name]

    def slot_of(self, prim: Usd.Prim, geometry: Usd.Prim) -> str:
        """Slot id of the material bound to ``prim`` (a gprim or GeomSubset of ``geometry``)."""
        material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        if not material:
            return self._display_slot(geometry)
        path = str(material.GetPath())
        if path not in self.material_slot:
            converted, uv = convert_material(material, self.time, self.warnings, self.options.max_texture_size)
            name = material.GetPrim().GetName()
            self.material_slot[path] = None if converted is None else self._new_slot(path, name, converted, uv)
        return self.material_slot[path] or self._display_slot(geometry)

    def color_name(self, slot_id: str) -> str | None:
        base = self.materials[slot_id].base_color
        return base.name if isinstance(base, PrimvarColor) else None

    # -- geometry ---------------------------------------------------------------------------
    def subdivide(self, prim: Usd.Prim, poly, scheme: str):
        """``poly`` refined as the stage options say (None for the parent map when not)."""
        path = str(prim.GetPath())
        level = self.options.subdivision_level
        while level > 0 and refined_faces(poly, scheme, level) > self.options.subdivision_max_faces:
            level -= 1
        if level == 0:
            self.subdivision["cage"].append(path)
            return poly, None
        if level < self.options.subdivision_level:
            self.subdivision["lowered"].append(path)
        self.subdivision["refined"].append(path)
        return refine(poly, scheme, level)

    def geometry(self, prim: Usd.Prim, matrix: np.ndarray) -> list[MeshData]:
        """Slot-split triangle meshes of a Mesh or gprim, transformed by ``matrix``."""
        kind = prim.GetTypeName()
        gprim = UsdGeom.Gprim(prim)
        slots = [self.slot_of(prim, prim)]
        subsets = (UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets() if kind == "Mesh" else [])
        for subset in subsets:
            slots.append(self.slot_of(subset.GetPrim(), prim))
        parent = None
        if kind == "Mesh":
            mesh = UsdGeom.Mesh(prim)
            colors = next((self.color_name(s) for s in slots if self.color_name(s)), None)
            skinned = self.skinned.get(str(prim.GetPath()))
            poly = mesh_polygons(mesh, self.time, self.slot_uv.get(slots[0]), colors, self.warnings,
                                 points=None if skinned is None else skinned[0])
            if poly is None:
                return []
            if skinned is not None:
                poly = replace(poly, normals=None, smooth=True)
            scheme = mesh.GetSubdivisionSchemeAttr().Get(self.time)
            if scheme in SCHEMES:
                poly, parent = self.subdivide(prim, poly, scheme)
        else:
            poly = gprim_polygons(prim, self.time)
        tri = triangulate(poly, matrix, f"{kind} {prim.GetPath()}", self.warnings)
        if tri is None:
            return []
        n_faces = len(poly.counts) if parent is None else int(parent.max()) + 1 if len(parent) else 0
        face_slot = np.zeros(max(n_faces, 1), dtype=np.int64)
        for k, subset in enumerate(subsets, start=1):
            faces = np.asarray(subset.GetIndicesAttr().Get(self.time) or [], dtype=np.int64)
            faces = faces[(faces >= 0) & (faces < len(face_slot))]
            face_slot[faces] = k
        if parent is not None:
            face_slot = face_slot[parent]
        names = sorted(set(slots), key=slots.index)
        if gprim.GetDoubleSidedAttr().Get(self.time):
            self.two_sided.update(names)
        return split_by_slot(tri, np.array([names.index(s) for s in slots])[face_slot], names)

    def add_geometry(self, prim: Usd.Prim) -> None:
        skinned = self.skinned.get(str(prim.GetPath()))
        matrix = self.world(prim) if skinned is None else self.axes @ _gf(skinned[1])
        parts = self.geometry(prim, matrix)
        for part in parts:
            name = self.unique(_key(prim.GetPath()) + (f"__{_key(self.preferred[part.slot])}" if len(parts) > 1
                                                       else ""))
            self.shapes[name] = part
            self.sources[name] = str(prim.GetPath())
        self.count("skinned Mesh" if skinned is not None else prim.GetTypeName())

    def point_instancer(self, prim: Usd.Prim) -> None:
        instancer = UsdGeom.PointInstancer(prim)
        label = f"PointInstancer {prim.GetPath()}"
        xforms = instancer.ComputeInstanceTransformsAtTime(self.time, self.time)
        indices = np.asarray(instancer.GetProtoIndicesAttr().Get(self.time) or [], dtype=np.int64)
        if len(xforms) != len(indices):
            self.warnings.append(f"{label}: {len(indices)} protoIndices but {len(xforms)} "
                                 "transforms; skipped")
            return
        mask = np.asarray(instancer.ComputeMaskAtTime(self.time) or [True] * len(indices), dtype=bool)
        local = finite(np.array([_gf(m) for m in xforms]).reshape(-1, 4, 4), "instance transforms", label)
        to_worlds = self.world(prim) @ local
        for k, target in enumerate(instancer.GetPrototypesRel().GetTargets()):
            root = self.stage.GetPrimAtPath(target)
            chosen = (indices == k) & mask
            if not root or not chosen.any():
                continue
            group = self.prototype(root, label)
            if group is None:
                continue
            gkey = self.unique(f"{_key(prim.GetPath())}__proto{k}")
            self.groups[gkey] = group
            key = self.unique(f"{gkey}__instances")
            self.shapes[key] = InstancesData(gkey, to_worlds[chosen])
            self.sources[key] = str(prim.GetPath())
        self.count("PointInstancer")

    def prototype(self, root: Usd.Prim, label: str) -> ShapeGroupData | None:
        """The geometry under a prototype root, relative to the root (stage units)."""
        inverse = np.linalg.inv(self.world(root))
        meshes: dict[str, MeshData] = {}
        it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies()))
        for prim in it:
            if self.skipped(prim):
                it.PruneChildren()
                continue
            kind = prim.GetTypeName()
            if kind == "PointInstancer":
                self.warnings.append(f"{label}: nested PointInstancer {prim.GetPath()} skipped "
                                     "(Mitsuba cannot nest instances)")
                self.unsupported[str(prim.GetPath())] = kind
                it.PruneChildren()
            elif kind == "Mesh" or kind in GPRIM_TYPES:
                for part in self.geometry(prim, inverse @ self.world(prim)):
                    if self.materials[part.slot].emission is not None:
                        self.warnings.append(f"{label}: emission of {prim.GetPath()} ignored "
                                             "inside instances")
                    meshes[self.unique(_key(prim.GetPath()))] = part
        if not meshes:
            self.warnings.append(f"{label}: prototype {root.GetPath()} has no geometry")
            return None
        return ShapeGroupData(meshes)

    # -- cameras and lights -----------------------------------------------------------------
    def camera_prim(self, prim: Usd.Prim) -> None:
        self.cameras.append(str(prim.GetPath()))
        wanted = self.options.camera
        if self.camera is not None or (wanted is not None and str(prim.GetPath()) != wanted):
            return
        cam = UsdGeom.Camera(prim).GetCamera(self.time)
        if cam.projection != Gf.Camera.Perspective:
            self.warnings.append(f"camera {prim.GetPath()}: orthographic projection rendered "
                                 "as perspective")
        if cam.horizontalApertureOffset or cam.verticalApertureOffset:
            self.warnings.append(f"camera {prim.GetPath()}: aperture offsets ignored")
        w = self.world(prim)
        origin = w[:3, 3]
        forward = w[:3, :3] @ [0.0, 0.0, -1.0]
        up = w[:3, :3] @ [0.0, 1.0, 0.0]
        forward, up = forward / np.linalg.norm(forward), up / np.linalg.norm(up)
        self.camera = SceneCamera(
            origin=tuple(map(float, origin)), target=tuple(map(float, origin + forward)),
            up=tuple(map(float, up)), fov_deg=float(cam.GetFieldOfView(Gf.Camera.FOVHorizontal)),
            aspect=float(cam.horizontalAperture / cam.verticalAperture))
        self.camera_path = str(prim.GetPath())
        self.count("Camera")

    def light(self, prim: Usd.Prim) -> None:
        entry = self.lights.convert(prim, self.world(prim))
        if isinstance(entry, EnvironmentData) and any(
                isinstance(e, EnvironmentData) for e in self.emitters.values()):
            self.warnings.append(f"DomeLight {prim.GetPath()} ignored: one environment per scene")
            return
        key = self.unique(_key(prim.GetPath()))
        self.emitters[key] = entry
        self.sources[key] = str(prim.GetPath())
        self.count(prim.GetTypeName())

    # -- traversal --------------------------------------------------------------------------
    def skipped(self, prim: Usd.Prim) -> bool:
        if not prim.IsA(UsdGeom.Imageable):
            return False
        img = UsdGeom.Imageable(prim)
        purpose = img.ComputePurpose()
        return (img.ComputeVisibility(self.time) == UsdGeom.Tokens.invisible
                or (purpose != UsdGeom.Tokens.default_ and purpose not in self.options.purposes))

    def unsupported_prim(self, prim: Usd.Prim, it) -> None:
        kind = prim.GetTypeName()
        skipped = sum(1 for _ in Usd.PrimRange(prim, Usd.TraverseInstanceProxies())) - 1
        self.unsupported[str(prim.GetPath())] = kind
        self.warnings.append(f"unsupported prim type {kind!r} at {prim.GetPath()}: skipped"
                             + (f" with its {skipped} descendants" if skipped else ""))
        it.PruneChildren()

    def record_variants(self, prim: Usd.Prim) -> None:
        sets = prim.GetVariantSets()
        self.variant_sets[str(prim.GetPath())] = {
            name: {"choices": list(sets.GetVariantSet(name).GetVariantNames()),
                   "selected": sets.GetVariantSet(name).GetVariantSelection()} for name in sets.GetNames()}

    def run(self) -> ConvertedScene:
        it = iter(Usd.PrimRange.Stage(self.stage, Usd.TraverseInstanceProxies()))
        for prim in it:
            kind = prim.GetTypeName()
            if prim.HasVariantSets():
                self.record_variants(prim)
            if self.skipped(prim):
                it.PruneChildren()
                continue
            if prim.IsA(UsdGeom.Xformable):
                self.pivots[str(prim.GetPath())] = tuple(float(v) for v in self.world(prim)[:3, 3])
            if prim.IsInstance():
                self.count("instance")
            if kind == "Mesh" or kind in GPRIM_TYPES:
                self.add_geometry(prim)
            elif kind == "PointInstancer":
                self.point_instancer(prim)
                it.PruneChildren()
            elif kind == "Camera":
                self.camera_prim(prim)
            elif kind in LIGHT_TYPES:
                self.light(prim)
            elif kind in _SHADING or kind in SKEL_TYPES:
                it.PruneChildren()
            elif kind not in _CONTAINERS:
                self.unsupported_prim(prim, it)
            elif kind == "" and any(n.startswith("xformOp:") for n in prim.GetPropertyNames()):
                self.warnings.append(f"untyped prim {prim.GetPath()}: its xformOps are ignored by "
                                     "USD (define it as an Xform)")
        return self.finish()

    def slot_names(self) -> dict[str, str]:
        """Provisional slot id -> final, stable slot name (see the module docstring)."""
        by_name: dict[str, list[str]] = {}
        for slot_id in sorted(self.materials):
            by_name.setdefault(self.preferred[slot_id], []).append(slot_id)
        out: dict[str, str] = {}
        for name, ids in by_name.items():
            first: dict[tuple, str] = {}  # content -> the first (sorted) id with it
            for slot_id in ids:
                first.setdefault((self.materials[slot_id], self.slot_uv[slot_id]), slot_id)
            for slot_id in ids:
                rep = first[(self.materials[slot_id], self.slot_uv[slot_id])]
                out[slot_id] = name if len(first) == 1 else _key(rep)
            if len(first) > 1:
                self.warnings.append(f"{len(first)} different materials are named {name!r}; their slots are "
                                     f"named by prim path: {sorted(set(out[i] for i in ids))}")
        taken = set(self.shapes) | set(self.groups) | set(self.emitters) | _RESERVED
        return {i: (n if n not in taken else f"{n}_material") for i, n in out.items()}

    def finish(self) -> ConvertedScene:
        if self.options.camera is not None and self.camera is None:
            raise SceneError(f"stage.camera: no camera {self.options.camera!r} in the stage; "
                             f"cameras: {self.cameras or 'none'}")
        self.subdivision_warnings()
        names = self.slot_names()
        materials: dict[str, SlotMaterial] = {}
        for slot_id, m in self.materials.items():
            if slot_id in self.two_sided and m.spec_trans == 0.0:
                m = replace(m, two_sided=True)
            materials.setdefault(names[slot_id], m)

        def renamed(mesh: MeshData) -> MeshData:
            return replace(mesh, slot=names[mesh.slot])

        shapes = {k: renamed(v) if isinstance(v, MeshData) else v for k, v in self.shapes.items()}
        groups = {k: ShapeGroupData({n: renamed(m) for n, m in g.meshes.items()}) for k, g in self.groups.items()}
        envs = {k: v for k, v in self.emitters.items() if isinstance(v, EnvironmentData)}
        others = {k: v for k, v in self.emitters.items() if k not in envs}
        time = self.time.GetValue() if not self.time.IsEarliestTime() else None
        record = {"variants": {p: {n: v["selected"] for n, v in sets.items()}
                               for p, sets in sorted(self.variant_sets.items())},
                  "camera": self.camera_path, "time_code": time, "purposes": list(self.options.purposes),
                  "subdivision": {"level": self.options.subdivision_level,
                                  **{k: len(v) for k, v in self.subdivision.items()}},
                  "up_axis": self.up_axis, "meters_per_unit": self.mpu}
        return ConvertedScene(
            scene_dict={**materials, **groups, **shapes, **others, **envs}, camera=self.camera,
            slots=list(materials), warnings=self.warnings, meters_per_unit=self.mpu,
            up_axis=self.up_axis, sources=self.sources, pivots=self.pivots, cameras=self.cameras,
            unsupported=self.unsupported, counts=self.counts, variant_sets=self.variant_sets,
            stage_record=record)

    def subdivision_warnings(self) -> None:
        sub, opts = self.subdivision, self.options
        if sub["cage"]:
            why = ("stage.subdivision_level is 0" if opts.subdivision_level == 0 else
                   f"refining would exceed stage.subdivision_max_faces = {opts.subdivision_max_faces}")
            self.warnings.append(f"{len(sub['cage'])} subdivision meshes render their control cage ({why}; "
                                 f"first: {sub['cage'][0]})")
        if sub["lowered"]:
            self.warnings.append(f"{len(sub['lowered'])} subdivision meshes refined below level "
                                 f"{opts.subdivision_level} to stay within stage.subdivision_max_faces "
                                 f"(first: {sub['lowered'][0]})")


def convert_stage(stage: Usd.Stage, options: StageOptions | None = None,
                  warnings: list[str] | None = None) -> ConvertedScene:
    """Convert a composed stage; see the module docstring for what is handled. ``warnings``:
    earlier ones (from opening the stage) to start the list with."""
    return _Converter(stage, options or StageOptions(), list(warnings or [])).run()
