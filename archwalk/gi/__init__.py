"""Bounce light (issue 19): diffuse indirect light from the sun and the sky, computed on the CPU
with the project's BVH ray caster (`archwalk.walk.raycast.RayCaster`).  Pure numpy/numba, no GL.

* `lights` — the sun and sky as light sources, in the lighting pass's own units.
* `surfaces` — what light sees of a `Scene`: opaque triangles, their albedo, glass left out.
* `pathtrace` — the reference: Monte Carlo irradiance at points, with its standard error.
* `probes` — the baked representation (a probe grid: L2 SH irradiance + DDGI distance moments)
  and `sample`, the lookup the lighting pass will do.
* `bake` — filling the probes (progressive, several bounces); `cache` — keeping bakes on disk.
* `visibility` — the bake's lookup at its rays' hits: `probes.cage` with shadow rays where the
  distance moments cannot tell whether a probe sees the point (what keeps sealed rooms dark).
* `extent` — where to bake: the building's box (`bake_bounds`), not the site around it.

Units everywhere: "irradiance" means E / pi, the quantity that a Lambertian surface multiplies
by its albedo to give outgoing radiance (the renderer's ``albedo * (sun * cos + ambient(n))``);
see `lights`.  The lighting pass uses a grid set with `Renderer.set_irradiance`
(archwalk/render/irradiance.py, archwalk/shaders/inc_gi.glsl).
"""
