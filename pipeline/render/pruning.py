"""Automatic pruning: reject a sampled perturbation and re-sample when the camera is inside or
too close to geometry, the hotspot is occluded, one flat surface fills the view, or a cheap
low-spp preview is nearly black or mostly blown out. Thresholds come from the space's
``pruning`` section; attempt k of item i is ``sample_perturbation(space, i, k)``, so the accepted
perturbation is a pure function of (space, seed, index) and the scene's content.

Needs a JIT variant (llvm_ad_rgb or cuda_ad_rgb): rays are traced in batches."""
from __future__ import annotations

import functools
from collections import Counter

import drjit as dr
import mitsuba as mi
import numpy as np

from pipeline.perturb.sampling import preview_seed, sample_perturbation
from pipeline.scenes import SceneError, apply_perturbation, scene_info
from pipeline.scenes.check import check_space
from schemas.perturbation import Perturbation, PruningRecord
from schemas.spec import PerturbationSpace, PruningSpec

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
PREVIEW_INTEGRATOR = {"type": "path", "max_depth": 8}


class PruningError(SceneError):
    """A space yields too few valid perturbations (every attempt for an item was rejected)."""


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit directions spread evenly over the sphere."""
    k = np.arange(n) + 0.5
    y = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - y * y)
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=1)


def cast(scene: mi.Scene, origins: np.ndarray, directions: np.ndarray):
    """First hits of rays (N, 3) -> (t (N,) inf on a miss, geometric normals (N, 3), hit
    points (N, 3)); one kernel launch."""
    def vec(a, kind):
        return kind(*[mi.Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)])

    si = scene.ray_intersect(mi.Ray3f(vec(origins, mi.Point3f), vec(directions, mi.Vector3f)))
    valid = si.is_valid()
    dr.eval(valid, si.t, si.n, si.p)
    valid = np.array(valid, dtype=bool).reshape(-1)
    t = np.where(valid, np.array(si.t, dtype=np.float64).reshape(-1), np.inf)
    n = np.array(si.n, dtype=np.float64).reshape(3, -1).T
    p = np.array(si.p, dtype=np.float64).reshape(3, -1).T
    return t, n, p


def preview_sensor(scene: mi.Scene, size: int):
    """A ``size``-pixel-wide perspective sensor with the scene film's aspect, cached per scene;
    its ``to_world`` and ``x_fov`` follow the scene's sensor on each call."""
    info = scene_info(scene)
    sensor = scene.sensors()[0]
    width, height = sensor.film().crop_size()
    shape = (size, max(1, round(size * height / width)))
    if info.preview_sensor is None or tuple(info.preview_sensor.film().crop_size()) != shape:
        info.preview_sensor = mi.load_dict({
            "type": "perspective", "fov_axis": "x", "fov": 45.0,
            "film": {"type": "hdrfilm", "width": shape[0], "height": shape[1], "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent"}})
    params, source = mi.traverse(info.preview_sensor), mi.traverse(sensor)
    params["to_world"] = source["to_world"]
    params["x_fov"] = source["x_fov"]
    params.update()
    return info.preview_sensor


@functools.cache
def _path_tracer(variant: str) -> mi.Integrator:
    """The previews' integrator (whatever the scene's own): a path tracer, so a perturbation is
    accepted or rejected alike in a dataset, a reference probe and ``mcdp preview`` (one per
    Mitsuba ``variant``)."""
    return mi.load_dict(PREVIEW_INTEGRATOR)


def _primary_rays(sensor) -> tuple[np.ndarray, np.ndarray]:
    """Origins and directions (N, 3) of one ray through each pixel centre of ``sensor``."""
    w, h = sensor.film().crop_size()
    y, x = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    rays, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(mi.Float(x.ravel()), mi.Float(y.ravel())),
                                mi.Point2f(0.5, 0.5))
    dr.eval(rays.o, rays.d)
    return (np.array(rays.o, dtype=np.float64).reshape(3, -1).T,
            np.array(rays.d, dtype=np.float64).reshape(3, -1).T)


def flat_fraction(t: np.ndarray, n: np.ndarray, p: np.ndarray) -> float:
    """Share of pixels on the most common plane (normal within ~4 degrees, offset within 2 cm)."""
    hit = np.isfinite(t)
    if not hit.any():
        return 0.0
    nn = n[hit] / np.linalg.norm(n[hit], axis=1, keepdims=True)
    keys = np.concatenate([np.rint(nn * 16.0), np.rint((nn * p[hit]).sum(axis=1, keepdims=True) / 0.02)], axis=1)
    _, counts = np.unique(keys, axis=0, return_counts=True)
    return float(counts.max()) / len(t)


def evaluate(scene: mi.Scene, p: Perturbation, spec: PruningSpec, space_seed: int
             ) -> tuple[str | None, dict[str, float]]:
    """(first failed check or None, measures) of a perturbation already applied to ``scene``."""
    origin = np.asarray(p.camera.origin, dtype=np.float64)
    target = np.asarray(p.camera.target, dtype=np.float64)
    # every geometric check's rays in one cast: probes around the camera, the hotspot, primaries
    rays = {}
    if spec.min_distance_m is not None:
        dirs = fibonacci_sphere(spec.probe_rays)
        rays["probe"] = (np.repeat(origin[None], len(dirs), axis=0), dirs)
    if spec.hotspot_radius_m is not None:
        d = target - origin
        rays["hotspot"] = (origin[None], (d / np.linalg.norm(d))[None])
    previews = spec.min_mean_luminance is not None or spec.max_blown_fraction is not None
    sensor = preview_sensor(scene, spec.preview_size) if previews or spec.max_flat_fraction is not None else None
    if spec.max_flat_fraction is not None:
        rays["primary"] = _primary_rays(sensor)
    hits = {}
    if rays:
        t, n, hit_p = cast(scene, np.concatenate([o for o, _ in rays.values()]),
                           np.concatenate([d for _, d in rays.values()]))
        bounds = np.cumsum([0] + [len(o) for o, _ in rays.values()])
        hits = {k: (t[a:b], n[a:b], hit_p[a:b]) for k, a, b in zip(rays, bounds[:-1], bounds[1:])}
    measures: dict[str, float] = {}
    if "probe" in hits:
        t, n, _ = hits["probe"]
        hit = np.isfinite(t)
        if hit.any():
            measures["min_distance_m"] = float(t.min())
            measures["back_face_fraction"] = float(np.mean((n[hit] * rays["probe"][1][hit]).sum(axis=1) > 0.0))
            if measures["back_face_fraction"] > 0.5:
                return "inside_geometry", measures
            if measures["min_distance_m"] < spec.min_distance_m:
                return "too_close", measures
    if "hotspot" in hits:
        t, _, hit_p = hits["hotspot"]
        distance = np.linalg.norm(target - origin)
        visible = (not np.isfinite(t[0]) or t[0] >= distance
                   or float(np.linalg.norm(hit_p[0] - target)) <= spec.hotspot_radius_m)
        measures["hotspot_visible"] = float(visible)
        if not visible:
            return "hotspot_occluded", measures
    if "primary" in hits:
        measures["flat_fraction"] = flat_fraction(*hits["primary"])
        if measures["flat_fraction"] > spec.max_flat_fraction:
            return "flat_surface", measures
    if previews:
        img = np.array(mi.render(scene, sensor=sensor, integrator=_path_tracer(mi.variant()), spp=spec.preview_spp,
                                 seed=preview_seed(space_seed, p.index, p.attempt)))[..., :3]
        lum = np.nan_to_num(img, nan=0.0, posinf=1e6) @ LUMINANCE
        measures["mean_luminance"] = float(lum.mean())
        measures["blown_fraction"] = float(np.mean(lum >= 1.0))
        if spec.min_mean_luminance is not None and measures["mean_luminance"] < spec.min_mean_luminance:
            return "too_dark", measures
        if spec.max_blown_fraction is not None and measures["blown_fraction"] > spec.max_blown_fraction:
            return "blown_out", measures
    return None, measures


def sample_valid_perturbation(space: PerturbationSpace, index: int,
                              scene: mi.Scene) -> tuple[Perturbation, PruningRecord]:
    """The first of ``sample_perturbation(space, index, attempt)``, attempt = 0, 1, ... that
    passes every pruning check on ``scene`` (built by ``build_scene`` from the space's scene),
    and the record of the attempts. The accepted perturbation is left applied to ``scene``.
    PruningError after ``space.pruning.max_attempts`` rejections."""
    check_space(space, scene_info(scene).conv)
    spec = space.pruning
    rejections: Counter[str] = Counter()
    for attempt in range(spec.max_attempts):
        p = sample_perturbation(space, index, attempt)
        apply_perturbation(scene, p)
        reason, measures = evaluate(scene, p, spec, space.seed)
        if reason is None:
            return p, PruningRecord(index=index, attempts=attempt + 1, rejections=dict(rejections),
                                    measures=measures)
        rejections[reason] += 1
    counts = ", ".join(f"{k}: {v}" for k, v in rejections.most_common())
    raise PruningError(
        f"perturbation space of {space.scene!r} yields too few valid perturbations: all "
        f"{spec.max_attempts} attempts for item {index} were rejected ({counts}); widen "
        "camera_boxes / hotspots or relax the pruning thresholds (pruning.*)")
