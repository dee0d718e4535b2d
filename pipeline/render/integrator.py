"""One-pass path tracer that also records denoising features and their second moments.

The features come from the path's first vertex, which the path tracer computes anyway:
albedo (diffuse reflectance), shading normal (world space), depth (ray distance t, 0 on a miss)
and visibility (the first vertex's next-event shadow ray: 1 unoccluded, 0 occluded or a
back-facing light sample; 1 when the camera ray hits an emitter, 0 on a miss). Per-sample
values are what ``pipeline.render.ladder`` accumulates into means and variances.
"""
from __future__ import annotations

from pipeline.core.variant import select_variant

select_variant()  # the integrator subclasses a variant's class: a variant must be set first

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

from pipeline.render.channels import AOV_CHANNELS, INTEGRATOR_NAME  # noqa: E402


def _mis_weight(pdf_a, pdf_b):
    """Power heuristic; 0 where it is not finite (e.g. an infinite grazing-angle pdf)."""
    a2 = dr.square(pdf_a)
    w = a2 / (a2 + dr.square(pdf_b))
    return dr.detach(dr.select(dr.isfinite(w), w, 0.0))


def _first_vertex(scene, si, bsdf, ds_em, em_weight, sample_em):
    """(visibility, albedo, shading normal, depth) at the camera ray's hit ``si``: visible when
    it is an emitter or the emitter sample ``ds_em`` (sampled where ``sample_em``) reached a
    light on the facing side; all 0 on a miss."""
    facing = dr.dot(si.n, ds_em.d) * dr.sign(dr.dot(si.n, si.wi)) > 0
    unoccluded = sample_em & dr.any(em_weight != 0.0) & facing
    hit_emitter = si.is_valid() & (si.emitter(scene) != None)  # noqa: E711
    vis = dr.select(hit_emitter | unoccluded, 1.0, 0.0)
    albedo = dr.select(si.is_valid(), bsdf.eval_diffuse_reflectance(si, si.is_valid()), 0.0)
    normal = dr.select(si.is_valid(), si.sh_frame.n, 0.0)
    dist = dr.select(si.is_valid(), si.t, 0.0)
    return vis, albedo, normal, dist


def _roulette(beta, eta, depth, rr_depth: int, sampler, active):
    """Russian roulette from depth ``rr_depth`` on (survival probability max(beta) eta^2, at most
    0.95; one sample drawn on every lane): the reweighted throughput and the lanes that go on."""
    beta_max = dr.max(beta)
    active &= beta_max != 0.0
    rr_prob = dr.minimum(beta_max * dr.square(eta), 0.95)
    rr_active = depth >= rr_depth
    beta = dr.select(rr_active, beta * dr.rcp(rr_prob), beta)
    active &= ~rr_active | (sampler.next_1d() < rr_prob)
    return beta, active


class FeaturePathIntegrator(mi.SamplingIntegrator):
    """Unidirectional path tracer with NEE + MIS and Russian roulette (as Mitsuba's ``path``),
    returning colour and the first-vertex features as AOVs."""

    def __init__(self, props: mi.Properties):
        super().__init__(props)
        self.max_depth = int(props.get("max_depth", 8))
        self.rr_depth = int(props.get("rr_depth", 5))

    def aov_names(self) -> list[str]:
        return AOV_CHANNELS

    @dr.syntax
    def sample(self, scene: mi.Scene, sampler: mi.Sampler, ray: mi.RayDifferential3f,
               medium: mi.Medium = None, active: mi.Bool = True):
        bsdf_ctx = mi.BSDFContext()
        ray = mi.Ray3f(ray)
        L = mi.Spectrum(0.0)
        beta = mi.Spectrum(1.0)
        eta = mi.Float(1.0)
        depth = mi.UInt32(0)
        active = mi.Bool(active)
        si_prev = dr.zeros(mi.Interaction3f)  # only what emitter pdfs need (t, time, wavelengths, p, n)
        bsdf_pdf_prev = mi.Float(1.0)
        bsdf_delta_prev = mi.Bool(True)
        albedo = mi.Color3f(0.0)
        normal = mi.Normal3f(0.0)
        dist = mi.Float(0.0)
        vis = mi.Float(0.0)

        while dr.hint(active, max_iterations=self.max_depth, label="mcdp_features"):
            si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=(depth == 0),
                                     active=active)
            bsdf = si.bsdf(ray)
            first = active & (depth == 0)

            ds = mi.DirectionSample3f(scene, si=si, ref=si_prev)
            mis = _mis_weight(bsdf_pdf_prev, scene.pdf_emitter_direction(si_prev, ds, ~bsdf_delta_prev))
            Le = beta * mis * ds.emitter.eval(si, active)

            active_next = active & (depth + 1 < self.max_depth) & si.is_valid()
            # Emitter sampling; at the first vertex it always runs (its shadow ray is the
            # visibility feature), elsewhere only on smooth BSDFs.
            smooth = mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            sample_em = (active_next & smooth) | (first & si.is_valid())
            ds_em, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), True, sample_em)
            sample_em &= ds_em.pdf != 0.0
            use_em = sample_em & smooth & active_next
            # one BSDF call evaluates the emitter direction and samples the next one (as `path`)
            bsdf_val, bsdf_pdf, bsdf_sample, bsdf_weight = bsdf.eval_pdf_sample(
                bsdf_ctx, si, si.to_local(ds_em.d), sampler.next_1d(), sampler.next_2d(), active_next)
            mis_em = dr.select(ds_em.delta, 1.0, _mis_weight(ds_em.pdf, bsdf_pdf))
            Lr = dr.select(use_em, beta * mis_em * bsdf_val * em_weight, 0.0)

            if first:
                vis, albedo, normal, dist = _first_vertex(scene, si, bsdf, ds_em, em_weight, sample_em)

            L = L + Le + Lr
            ray = si.spawn_ray(si.to_world(bsdf_sample.wo))
            eta *= bsdf_sample.eta
            beta *= bsdf_weight
            si_prev = mi.Interaction3f(si.t, si.time, si.wavelengths, si.p, si.n)
            bsdf_pdf_prev = bsdf_sample.pdf
            bsdf_delta_prev = mi.has_flag(bsdf_sample.sampled_type, mi.BSDFFlags.Delta)

            beta, active_next = _roulette(beta, eta, depth, self.rr_depth, sampler, active_next)
            depth[si.is_valid()] += 1
            active = active_next

        features = [albedo[0], albedo[1], albedo[2], normal[0], normal[1], normal[2], dist, vis]
        return L, mi.Bool(True), features


def register() -> None:
    """Register the integrator under ``INTEGRATOR_NAME`` (call after ``mi.set_variant``)."""
    mi.register_integrator(INTEGRATOR_NAME, lambda props: FeaturePathIntegrator(props))
