"""Seeded, order-independent sampling of perturbations from a perturbation space."""
from pipeline.perturb.sampling import render_seeds, sample_perturbation

__all__ = ["render_seeds", "sample_perturbation"]
