"""USD stage -> ``ConvertedScene`` (Mitsuba world: metres, Y up, column-vector matrices).

Handled: Mesh (with GeomSubset material bindings), Xform/Scope hierarchy, Camera, RectLight,
SphereLight, UsdPreviewSurface materials. Invisible prims and guide/proxy purposes are skipped;
every other prim type is reported in the warnings together with what was skipped."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdLux, UsdShade

from pipeline.scenes.assets import check_layer_tree, check_stage_assets
from pipeline.scenes.converted import ConvertedScene, MeshData, SceneCamera
from pipeline.scenes.errors import SceneError
from pipeline.scenes.usd_material import convert_material, default_principled
from pipeline.scenes.usd_mesh import split_by_slot, triangulate

#: Prim types whose subtree is converted without comment (shading networks are read through
#: material bindings; untyped prims are plain namespace).
_CONTAINERS = {"", "Xform", "Scope", "GeomSubset"}
_SHADING = {"Material", "Shader", "NodeGraph"}
#: Names that a slot or shape must not take in the Mitsuba scene dict.
_RESERVED = {"type", "sensor", "integrator"}
#: Slot of meshes without a bound material (UsdPreviewSurface defaults).
UNBOUND_SLOT = "unbound"


def stage_time(stage: Usd.Stage) -> Usd.TimeCode:
    """Start time code when the stage authors a time range, else default-or-first sample."""
    if stage.HasAuthoredTimeCodeRange():
        return Usd.TimeCode(stage.GetStartTimeCode())
    return Usd.TimeCode.EarliestTime()


def open_stage(path: Path, root: Path | None = None) -> Usd.Stage:
    """Open a USD file; with ``root``, refuse (SceneError) any layer or asset outside it."""
    if root is not None:
        check_layer_tree(path, root)
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    try:
        stage = Usd.Stage.Open(str(path))
    except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
        raise SceneError(f"cannot open USD stage {path}: {exc}") from exc
    if stage is None:
        raise SceneError(f"cannot open USD stage {path}")
    if root is not None:
        check_stage_assets(stage, root, stage_time(stage))
    return stage


def axis_matrix(up_axis: str, meters_per_unit: float) -> np.ndarray:
    """4x4 map from stage coordinates to Mitsuba world (metres, Y up): Z-up (x, y, z) ->
    (x, z, -y), then scaling by ``meters_per_unit``."""
    m = np.eye(4)
    if up_axis == UsdGeom.Tokens.z:
        m[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    m[:3, :3] *= meters_per_unit
    return m


def _area(radiance: np.ndarray) -> dict:
    return {"type": "area", "radiance": {"type": "rgb", "value": radiance.tolist()}}


def _key(path) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", str(path).strip("/"))


class _Converter:
    def __init__(self, stage: Usd.Stage):
        self.stage = stage
        self.time = stage_time(stage)
        self.up_axis = str(UsdGeom.GetStageUpAxis(stage))
        self.mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
        self.axes = axis_matrix(self.up_axis, self.mpu)
        self.xforms = UsdGeom.XformCache(self.time)
        self.warnings: list[str] = []
        self.names = set(_RESERVED)
        self.bsdfs: dict[str, dict] = {}
        self.material_slot: dict[str, str] = {}
        self.shapes: dict[str, MeshData] = {}
        self.emitters: dict[str, dict] = {}
        self.camera: SceneCamera | None = None
        self.subdivided: list[str] = []
        self.double_sided: list[str] = []

    def unique(self, name: str) -> str:
        base, i = name, 1
        while name in self.names:
            name, i = f"{base}_{i}", i + 1
        self.names.add(name)
        return name

    def world(self, prim: Usd.Prim) -> np.ndarray:
        """4x4 column-vector local -> Mitsuba world matrix (Gf matrices are row-vector)."""
        return self.axes @ np.array(self.xforms.GetLocalToWorldTransform(prim)).T

    # -- materials --------------------------------------------------------------------------
    def slot_of(self, prim: Usd.Prim) -> str:
        material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        if not material:
            if UNBOUND_SLOT not in self.material_slot:
                self.warnings.append(f"meshes without a bound material (first: {prim.GetPath()}) "
                                     f"use slot {UNBOUND_SLOT!r} (UsdPreviewSurface defaults)")
                slot = self.unique(UNBOUND_SLOT)
                self.bsdfs[slot] = default_principled()
                self.material_slot[UNBOUND_SLOT] = slot
            return self.material_slot[UNBOUND_SLOT]
        path = str(material.GetPath())
        if path not in self.material_slot:
            slot = self.unique(material.GetPrim().GetName())
            if slot != material.GetPrim().GetName():
                self.warnings.append(f"material {path}: name taken, slot renamed {slot!r}")
            self.bsdfs[slot] = convert_material(material, self.time, self.warnings)
            self.material_slot[path] = slot
        return self.material_slot[path]

    # -- prims ------------------------------------------------------------------------------
    def mesh(self, prim: Usd.Prim) -> None:
        mesh = UsdGeom.Mesh(prim)
        tri = triangulate(mesh, self.world(prim), self.time, self.warnings)
        if tri is None:
            return
        if mesh.GetSubdivisionSchemeAttr().Get(self.time) != UsdGeom.Tokens.none:
            self.subdivided.append(str(prim.GetPath()))
        if mesh.GetDoubleSidedAttr().Get(self.time):
            self.double_sided.append(str(prim.GetPath()))
        n_faces = len(mesh.GetFaceVertexCountsAttr().Get(self.time))
        slots = [self.slot_of(prim)]
        face_slot = np.zeros(n_faces, dtype=np.int64)
        for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
            faces = np.asarray(subset.GetIndicesAttr().Get(self.time) or [], dtype=np.int64)
            faces = faces[(faces >= 0) & (faces < n_faces)]
            slots.append(self.slot_of(subset.GetPrim()))
            face_slot[faces] = len(slots) - 1
        names = sorted(set(slots), key=slots.index)
        parts = split_by_slot(tri, np.array([names.index(s) for s in slots])[face_slot], names)
        for part in parts:
            name = _key(prim.GetPath()) + (f"__{part.slot}" if len(parts) > 1 else "")
            self.shapes[self.unique(name)] = part

    def camera_prim(self, prim: Usd.Prim) -> None:
        if self.camera is not None:
            self.warnings.append(f"camera {prim.GetPath()} ignored: the first camera is used")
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

    def radiance(self, light, area_m2: float, label: str) -> np.ndarray:
        """color * intensity * 2^exposure, divided by the world area (m^2) if normalize."""
        if light.GetEnableColorTemperatureAttr().Get(self.time):
            self.warnings.append(f"{label}: colour temperature ignored")
        t = self.time
        value = (np.array(light.GetColorAttr().Get(t), dtype=float)
                 * light.GetIntensityAttr().Get(t) * 2.0 ** light.GetExposureAttr().Get(t))
        return value / area_m2 if light.GetNormalizeAttr().Get(self.time) else value

    def rect_light(self, prim: Usd.Prim) -> None:
        light = UsdLux.RectLight(prim)
        label = f"RectLight {prim.GetPath()}"
        if light.GetTextureFileAttr().Get(self.time):
            self.warnings.append(f"{label}: texture ignored")
        width, height = light.GetWidthAttr().Get(self.time), light.GetHeightAttr().Get(self.time)
        # Mitsuba's rectangle spans [-1, 1]^2 with normal +Z; a RectLight emits along its -Z.
        to_world = (self.world(prim) @ np.diag([width / 2, height / 2, 1.0, 1.0])
                    @ np.diag([1.0, -1.0, -1.0, 1.0]))
        area = float(np.linalg.norm(np.cross(to_world[:3, 0], to_world[:3, 1]))) * 4.0
        radiance = self.radiance(light, area, label)
        self.emitters[self.unique(_key(prim.GetPath()))] = {
            "type": "rectangle", "to_world": to_world, "emitter": _area(radiance)}

    def sphere_light(self, prim: Usd.Prim) -> None:
        light = UsdLux.SphereLight(prim)
        label = f"SphereLight {prim.GetPath()}"
        w = self.world(prim)
        radius = light.GetRadiusAttr().Get(self.time) * float(np.cbrt(abs(np.linalg.det(w[:3, :3]))))
        rgb = self.radiance(light, 4.0 * np.pi * radius ** 2, label)
        center = w[:3, 3].tolist()
        key = self.unique(_key(prim.GetPath()))
        if light.GetTreatAsPointAttr().Get(self.time):  # same power as the sphere: I = L pi r^2
            intensity = {"type": "rgb", "value": (rgb * np.pi * radius ** 2).tolist()}
            self.emitters[key] = {"type": "point", "position": center, "intensity": intensity}
        else:
            self.emitters[key] = {"type": "sphere", "center": center, "radius": radius,
                                  "emitter": _area(rgb)}

    def run(self) -> ConvertedScene:
        handlers = {"Mesh": self.mesh, "Camera": self.camera_prim,
                    "RectLight": self.rect_light, "SphereLight": self.sphere_light}
        it = iter(Usd.PrimRange.Stage(self.stage, Usd.TraverseInstanceProxies()))
        for prim in it:
            kind = prim.GetTypeName()
            if prim.IsA(UsdGeom.Imageable):
                img = UsdGeom.Imageable(prim)
                if (img.ComputeVisibility(self.time) == UsdGeom.Tokens.invisible
                        or img.ComputePurpose() in (UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy)):
                    it.PruneChildren()
                    continue
            if kind in handlers:
                handlers[kind](prim)
            elif kind in _SHADING:
                it.PruneChildren()
            elif kind not in _CONTAINERS:
                skipped = sum(1 for _ in Usd.PrimRange(prim, Usd.TraverseInstanceProxies())) - 1
                self.warnings.append(f"unsupported prim type {kind!r} at {prim.GetPath()}: skipped"
                                     + (f" with its {skipped} descendants" if skipped else ""))
                it.PruneChildren()
            elif kind == "" and any(n.startswith("xformOp:") for n in prim.GetPropertyNames()):
                self.warnings.append(f"untyped prim {prim.GetPath()}: its xformOps are ignored by "
                                     "USD (define it as an Xform)")
        if self.subdivided:
            self.warnings.append(f"{len(self.subdivided)} meshes request subdivision (first: "
                                 f"{self.subdivided[0]}); their control cage is rendered")
        if self.double_sided:
            self.warnings.append(f"{len(self.double_sided)} meshes are doubleSided (first: "
                                 f"{self.double_sided[0]}); Mitsuba BSDFs are one-sided")
        if not self.emitters:
            self.warnings.append("no RectLight or SphereLight: the scene renders black")
        return ConvertedScene(scene_dict={**self.bsdfs, **self.shapes, **self.emitters},
                              camera=self.camera, slots=list(self.bsdfs), warnings=self.warnings,
                              meters_per_unit=self.mpu, up_axis=self.up_axis)


def convert_stage(stage: Usd.Stage) -> ConvertedScene:
    """Convert a composed stage; see the module docstring for what is handled."""
    return _Converter(stage).run()
