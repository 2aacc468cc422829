"""Level of detail: simplified index ranges for distant geometry, made at load and cached.

`archwalk.lod.build` cuts every big primitive into clusters (cells of a fixed grid in the scene
frame) and simplifies each cluster to coarser levels that reuse the primitive's own vertices
(meshoptimizer's edge-collapse simplifier, borders locked so neighbouring clusters at different
levels never open cracks), keeping each level's geometric error in metres.
`archwalk.lod.cache` stores the result beside the scene cache, keyed by the geometry itself.
The renderer (`archwalk.render.lod`) picks per cluster the coarsest level whose error, projected
at the cluster's nearest box distance, stays below ``render.lod_pixel_error`` pixels (shadow
texels in the shadow maps).  Nothing here imports GL; collision never sees these levels.
"""
