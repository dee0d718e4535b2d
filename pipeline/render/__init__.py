"""Rendering: variant selection, the feature integrator and the progressive spp ladder."""
