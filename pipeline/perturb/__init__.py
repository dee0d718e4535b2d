"""Seeded, order-independent sampling of perturbations from a perturbation space, and the
pruning that rejects unusable ones."""
from pipeline.perturb.pruning import PruningError, sample_valid_perturbation
from pipeline.perturb.sampling import render_seeds, sample_perturbation

__all__ = ["PruningError", "render_seeds", "sample_perturbation", "sample_valid_perturbation"]
