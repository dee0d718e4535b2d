"""USD stage -> ``ConvertedScene`` (Mitsuba world: metres, Y up, column-vector matrices).

Handled: Mesh (GeomSubset material bindings, any polygons, normals and UVs) and the gprims of
``usd_gprim``; native instances (flattened through instance proxies) and PointInstancer
(Mitsuba shape groups and instances); Camera; the lights of ``usd_light``; UsdPreviewSurface and
MaterialX materials (``usd_material``), displayColor when no material is bound. Invisible prims
and guide/proxy purposes are skipped; every other prim type is listed in ``unsupported`` and in
the warnings together with what was skipped."""
from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdShade

from pipeline.scenes.converted import (
    ConvertedScene,
    EnvironmentData,
    InstancesData,
    MeshData,
    SceneCamera,
    ShapeGroupData,
    SlotMaterial,
)
from pipeline.scenes.errors import SceneError
from pipeline.scenes.usd_gprim import GPRIM_TYPES, gprim_polygons
from pipeline.scenes.usd_light import LIGHT_TYPES, LightReader
from pipeline.scenes.usd_material import convert_material, default_material
from pipeline.scenes.usd_mesh import mesh_polygons, split_by_slot, triangulate
from pipeline.scenes.usd_stage import stage_time
from schemas.spec import StageOptions

#: Prim types whose subtree is converted without comment (shading networks are read through
#: material bindings; untyped prims are plain namespace).
_CONTAINERS = {"", "Xform", "Scope", "GeomSubset"}
_SHADING = {"Material", "Shader", "NodeGraph"}
#: Names that a slot or shape must not take in the Mitsuba scene dict.
_RESERVED = {"type", "sensor", "integrator"}
#: Slot of geometry without a bound material and without displayColor.
UNBOUND_SLOT = "unbound"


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


class _Converter:
    def __init__(self, stage: Usd.Stage, options: StageOptions):
        self.stage, self.options = stage, options
        self.time = stage_time(stage, options.time_code)
        self.up_axis = str(UsdGeom.GetStageUpAxis(stage))
        self.mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
        self.axes = axis_matrix(self.up_axis, self.mpu)
        self.xforms = UsdGeom.XformCache(self.time)
        self.warnings: list[str] = []
        self.lights = LightReader(self.time, self.up_axis, self.warnings)
        self.names = set(_RESERVED)
        self.materials: dict[str, SlotMaterial] = {}
        self.material_slot: dict[str, str | None] = {}  # None: no usable surface
        self.slot_uv: dict[str, str | None] = {}
        self.groups: dict[str, ShapeGroupData] = {}
        self.shapes: dict = {}
        self.emitters: dict = {}
        self.sources: dict[str, str] = {}
        self.pivots: dict[str, tuple[float, float, float]] = {}
        self.cameras: list[str] = []
        self.camera: SceneCamera | None = None
        self.unsupported: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.subdivided: list[str] = []
        self.two_sided: set[str] = set()

    def unique(self, name: str) -> str:
        base, i = name, 1
        while name in self.names:
            name, i = f"{base}_{i}", i + 1
        self.names.add(name)
        return name

    def world(self, prim: Usd.Prim) -> np.ndarray:
        """4x4 column-vector local -> Mitsuba world matrix."""
        return self.axes @ _gf(self.xforms.GetLocalToWorldTransform(prim))

    def count(self, kind: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1

    # -- materials --------------------------------------------------------------------------
    def _new_slot(self, name: str, material: SlotMaterial, uv: str | None = None) -> str:
        slot = self.unique(name)
        self.materials[slot] = material
        self.slot_uv[slot] = uv
        return slot

    def _display_slot(self, prim: Usd.Prim) -> str:
        primvar = UsdGeom.Gprim(prim).GetDisplayColorPrimvar()
        colors = primvar.ComputeFlattened(self.time) if primvar and primvar.HasAuthoredValue() else None
        if colors is None or len(colors) == 0:
            if UNBOUND_SLOT not in self.material_slot:
                self.warnings.append(f"geometry without a bound material or displayColor (first: "
                                     f"{prim.GetPath()}) uses slot {UNBOUND_SLOT!r} (grey)")
                self.material_slot[UNBOUND_SLOT] = self._new_slot(UNBOUND_SLOT, default_material())
            return self.material_slot[UNBOUND_SLOT]
        rgb = np.clip(np.asarray(colors, dtype=float).reshape(-1, 3).mean(axis=0), 0.0, 1.0)
        if len(colors) > 1:
            self.warnings.append(f"{prim.GetPath()}: {primvar.GetInterpolation()} displayColor "
                                 "averaged to one colour")
        name = "display_" + "".join(f"{int(round(c * 255)):02x}" for c in rgb)
        if name not in self.material_slot:
            self.material_slot[name] = self._new_slot(name, default_material(rgb, "displayColor"))
        return self.material_slot[name]

    def slot_of(self, prim: Usd.Prim, geometry: Usd.Prim) -> str:
        """Slot of the material bound to ``prim`` (a gprim or GeomSubset of ``geometry``)."""
        material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        if not material:
            return self._display_slot(geometry)
        path = str(material.GetPath())
        if path not in self.material_slot:
            converted, uv = convert_material(material, self.time, self.warnings)
            name = material.GetPrim().GetName()
            self.material_slot[path] = None if converted is None else self._new_slot(name, converted, uv)
            if converted is not None and self.material_slot[path] != name:
                self.warnings.append(f"material {path}: name taken, slot renamed "
                                     f"{self.material_slot[path]!r}")
        return self.material_slot[path] or self._display_slot(geometry)

    # -- geometry ---------------------------------------------------------------------------
    def geometry(self, prim: Usd.Prim, matrix: np.ndarray) -> list[MeshData]:
        """Slot-split triangle meshes of a Mesh or gprim, transformed by ``matrix``."""
        kind = prim.GetTypeName()
        gprim = UsdGeom.Gprim(prim)
        slots = [self.slot_of(prim, prim)]
        subsets = (UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets() if kind == "Mesh" else [])
        if kind == "Mesh":
            mesh = UsdGeom.Mesh(prim)
            poly = mesh_polygons(mesh, self.time, self.slot_uv.get(slots[0]), self.warnings)
            if poly is None:
                return []
            if mesh.GetSubdivisionSchemeAttr().Get(self.time) != UsdGeom.Tokens.none:
                self.subdivided.append(str(prim.GetPath()))
        else:
            poly = gprim_polygons(prim, self.time)
        tri = triangulate(poly, matrix, f"{kind} {prim.GetPath()}", self.warnings)
        if tri is None:
            return []
        face_slot = np.zeros(len(poly.counts), dtype=np.int64)
        for subset in subsets:
            faces = np.asarray(subset.GetIndicesAttr().Get(self.time) or [], dtype=np.int64)
            faces = faces[(faces >= 0) & (faces < len(poly.counts))]
            slots.append(self.slot_of(subset.GetPrim(), prim))
            face_slot[faces] = len(slots) - 1
        names = sorted(set(slots), key=slots.index)
        if gprim.GetDoubleSidedAttr().Get(self.time):
            self.two_sided.update(names)
        return split_by_slot(tri, np.array([names.index(s) for s in slots])[face_slot], names)

    def add_geometry(self, prim: Usd.Prim) -> None:
        parts = self.geometry(prim, self.world(prim))
        for part in parts:
            name = self.unique(_key(prim.GetPath()) + (f"__{part.slot}" if len(parts) > 1 else ""))
            self.shapes[name] = part
            self.sources[name] = str(prim.GetPath())
        self.count(prim.GetTypeName())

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
        to_worlds = self.world(prim) @ np.array([_gf(m) for m in xforms]).reshape(-1, 4, 4)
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
        inverse = np.linalg.inv(_gf(self.xforms.GetLocalToWorldTransform(root)))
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
                matrix = inverse @ _gf(self.xforms.GetLocalToWorldTransform(prim))
                for part in self.geometry(prim, matrix):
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
        return (img.ComputeVisibility(self.time) == UsdGeom.Tokens.invisible
                or img.ComputePurpose() in (UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy))

    def unsupported_prim(self, prim: Usd.Prim, it) -> None:
        kind = prim.GetTypeName()
        skipped = sum(1 for _ in Usd.PrimRange(prim, Usd.TraverseInstanceProxies())) - 1
        self.unsupported[str(prim.GetPath())] = kind
        self.warnings.append(f"unsupported prim type {kind!r} at {prim.GetPath()}: skipped"
                             + (f" with its {skipped} descendants" if skipped else ""))
        it.PruneChildren()

    def run(self) -> ConvertedScene:
        it = iter(Usd.PrimRange.Stage(self.stage, Usd.TraverseInstanceProxies()))
        for prim in it:
            kind = prim.GetTypeName()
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
            elif kind in _SHADING:
                it.PruneChildren()
            elif kind not in _CONTAINERS:
                self.unsupported_prim(prim, it)
            elif kind == "" and any(n.startswith("xformOp:") for n in prim.GetPropertyNames()):
                self.warnings.append(f"untyped prim {prim.GetPath()}: its xformOps are ignored by "
                                     "USD (define it as an Xform)")
        return self.finish()

    def finish(self) -> ConvertedScene:
        if self.options.camera is not None and self.camera is None:
            raise SceneError(f"stage.camera: no camera {self.options.camera!r} in the stage; "
                             f"cameras: {self.cameras or 'none'}")
        if self.subdivided:
            self.warnings.append(f"{len(self.subdivided)} meshes request subdivision (first: "
                                 f"{self.subdivided[0]}); their control cage is rendered")
        materials = {slot: (replace(m, two_sided=True) if slot in self.two_sided and m.spec_trans == 0.0
                            else m) for slot, m in self.materials.items()}
        envs = {k: v for k, v in self.emitters.items() if isinstance(v, EnvironmentData)}
        others = {k: v for k, v in self.emitters.items() if k not in envs}
        conv = ConvertedScene(
            scene_dict={**materials, **self.groups, **self.shapes, **others, **envs}, camera=self.camera,
            slots=list(materials), warnings=self.warnings, meters_per_unit=self.mpu,
            up_axis=self.up_axis, sources=self.sources, pivots=self.pivots, cameras=self.cameras,
            unsupported=self.unsupported, counts=self.counts)
        if not conv.has_lights():
            self.warnings.append("no lights and no emissive materials: the scene renders black")
        return conv


def convert_stage(stage: Usd.Stage, options: StageOptions | None = None) -> ConvertedScene:
    """Convert a composed stage; see the module docstring for what is handled."""
    return _Converter(stage, options or StageOptions()).run()
