"""GPU collision: the object-ID probe and the colliders that answer from it.

* `archwalk.probe.idprobe` — `IdProbe`: renders small orthographic object-ID + depth images of
  boxes around the body (and pick probes along the view axis) into a ring of pixel-pack
  buffers; owns GL objects.
* `archwalk.probe.sync_collider` — `IdProbeCollider`: reads each probe back at once (exact
  per-step answers, a stall per query); ``archwalk walk --collision idbuffer``.
* `archwalk.probe.async_collider` — `AsyncIdProbeCollider`: probes ahead of the body each
  frame and reads them back 2 frames later, never waiting for the GPU; the viewer's collider.
* `archwalk.probe.cache` — `ProbeCache`: answers the body's queries from late probe images
  (pure numpy; here because only the asynchronous collider uses it and it knows the probe's
  pixel layout).
* `archwalk.probe.factory` — `make_collider`: the one place a collision method becomes a
  collider, for the viewer and the walk command.

Layering: this package sits beside `archwalk.render` and `archwalk.walk`, importing both
(the renderer's shader loader, the collider interface of `archwalk.walk.collide`); neither of
them imports it.
"""
