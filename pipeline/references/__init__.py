"""References: adaptive-spp path-traced references planned from low-resolution probes, and
NFOR-style references for training items."""
from pipeline.references.adaptive import AdaptiveResult, adaptive_spp, estimate_rel_mse
from pipeline.references.item import render_item_reference
from pipeline.references.nfor_style import nfor_reference
from pipeline.references.probe import ReferencePlan, plan_references, probe_item
from pipeline.references.result import ItemReference

__all__ = ["AdaptiveResult", "ItemReference", "ReferencePlan", "adaptive_spp", "estimate_rel_mse", "nfor_reference",
           "plan_references", "probe_item", "render_item_reference"]
