"""Rendering: the feature integrator, the progressive spp ladder, the render-ready scene, and
pruning of sampled perturbations against low-spp previews."""
