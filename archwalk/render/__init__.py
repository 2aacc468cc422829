"""GL rendering: everything that owns GL objects lives here.

* `context` — creating (EGL, offscreen) or adopting (a window's) OpenGL 3.3 contexts.
* `renderer.Renderer` — the scene on the GPU, the frame graph of passes, AOVs and picking.
* `surface` — where a finished frame goes (`OffscreenSurface`; the glfw window implements it).
* `framegraph`, `passes/` — resources, culling of unneeded passes, one class per pass.
* `gpu_scene`, `projection`, `frame`, `shaders`, `gl_extras` — the pieces they are made of.

Nothing here is imported by `archwalk.scene` or `archwalk.walk`; importing this package does not
import moderngl (its modules import it where they create GL objects).
"""
