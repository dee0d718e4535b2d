"""Seeded, order-independent sampling of perturbations from a perturbation space (pure: no
scene, no renderer; pruning against a scene is ``pipeline.render.pruning``)."""
from pipeline.perturb.sampling import render_seeds, sample_perturbation

__all__ = ["render_seeds", "sample_perturbation"]
