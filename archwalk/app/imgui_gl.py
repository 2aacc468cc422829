"""Dear ImGui (imgui-bundle) on the window: glfw input in, moderngl drawing out.

imgui-bundle's own Python backends draw with PyOpenGL, which archwalk does not depend on; this
module does the same job with the moderngl context the renderer already uses (GLSL in
``archwalk/shaders/ui_panel.*.glsl``).  It draws into whatever framebuffer is bound — the window,
right after ``Renderer.present`` — so the panel lies on top of the finished, post-processed image
and its text is never blurred or anti-aliased by the scene's passes.

Input is *forwarded* by the window (`archwalk.app.window.GlfwWindow.connect`), which decides who
gets what: while the cursor is captured for mouse-look nothing reaches ImGui's mouse (see
`UiInputRouter` in `archwalk.app.routing`).  Sizes: ImGui works in window (screen) coordinates,
the framebuffer in pixels; ``display_framebuffer_scale`` maps one to the other on HiDPI screens.
"""

from __future__ import annotations

import ctypes

import numpy as np

_NAMED_KEYS = {
    "TAB": "tab", "BACKSPACE": "backspace", "ENTER": "enter", "ESCAPE": "escape",
    "INSERT": "insert", "DELETE": "delete", "SPACE": "space", "LEFT": "left_arrow",
    "RIGHT": "right_arrow", "UP": "up_arrow", "DOWN": "down_arrow", "PAGE_UP": "page_up",
    "PAGE_DOWN": "page_down", "HOME": "home", "END": "end", "KP_ENTER": "keypad_enter",
    "LEFT_CONTROL": "left_ctrl", "RIGHT_CONTROL": "right_ctrl", "LEFT_SHIFT": "left_shift",
    "RIGHT_SHIFT": "right_shift", "LEFT_ALT": "left_alt", "RIGHT_ALT": "right_alt",
    "LEFT_SUPER": "left_super", "RIGHT_SUPER": "right_super", "MINUS": "minus",
    "PERIOD": "period", "COMMA": "comma", "SLASH": "slash", "SEMICOLON": "semicolon",
    "EQUAL": "equal", "APOSTROPHE": "apostrophe",
}
_MODIFIERS = {"left_ctrl": "mod_ctrl", "right_ctrl": "mod_ctrl", "left_shift": "mod_shift",
              "right_shift": "mod_shift", "left_alt": "mod_alt", "right_alt": "mod_alt",
              "left_super": "mod_super", "right_super": "mod_super"}


def _key_map(glfw, imgui) -> dict:
    table = {}
    for name, key in _NAMED_KEYS.items():
        table[getattr(glfw, f"KEY_{name}")] = getattr(imgui.Key, key)
    for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ":
        table[getattr(glfw, f"KEY_{c}")] = getattr(imgui.Key, c.lower())
    for d in range(10):
        table[getattr(glfw, f"KEY_{d}")] = getattr(imgui.Key, f"_{d}")
        table[getattr(glfw, f"KEY_KP_{d}")] = getattr(imgui.Key, f"keypad{d}")
    for f in range(1, 13):
        table[getattr(glfw, f"KEY_F{f}")] = getattr(imgui.Key, f"f{f}")
    return table


class ImGuiLayer:
    """One ImGui (+ ImPlot) context drawn with moderngl ``ctx``.

    Per frame: `new_frame` (window and framebuffer sizes, seconds since the last frame), the
    caller's ``imgui.*`` calls, then `render` (draws into the bound framebuffer).  Call
    `release` before the GL context goes away."""

    def __init__(self, ctx):
        import glfw
        from imgui_bundle import imgui, implot

        from archwalk.render.shaders import build_program

        self.imgui = imgui
        self.ctx = ctx
        self._context = imgui.create_context()
        self._plot_context = implot.create_context()
        implot.set_imgui_context(self._context)
        io = imgui.get_io()
        io.set_ini_filename("")         # no imgui.ini next to the user's files
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        platform = imgui.get_platform_io()
        limit = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 4096))
        platform.renderer_texture_max_width = platform.renderer_texture_max_height = limit
        imgui.style_colors_dark()
        self._keys = _key_map(glfw, imgui)
        self._program = build_program(ctx, "ui_panel.vert.glsl", "ui_panel.frag.glsl")
        self._vbo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self._ibo = ctx.buffer(reserve=1 << 15, dynamic=True)
        self._vao = ctx.vertex_array(
            self._program, [(self._vbo, "2f4 2f4 4f1", "in_pos", "in_uv", "in_color")],
            index_buffer=self._ibo, index_element_size=imgui.INDEX_SIZE)
        self._textures: dict[int, object] = {}   # GL name -> moderngl.Texture
        self.released = False

    # -- input (window callbacks, already routed) ---------------------------------------------
    def _io(self):
        self.imgui.set_current_context(self._context)
        return self.imgui.get_io()

    def on_key(self, key: int, down: bool) -> None:
        imkey = self._keys.get(key)
        if imkey is None:
            return
        io = self._io()
        io.add_key_event(imkey, down)
        mod = _MODIFIERS.get(imkey.name if hasattr(imkey, "name") else "")
        if mod:
            io.add_key_event(getattr(self.imgui.Key, mod), down)

    def on_char(self, codepoint: int) -> None:
        if 0 < codepoint < 0x110000:
            self._io().add_input_character(int(codepoint))

    def on_mouse_button(self, button: int, down: bool) -> None:
        if 0 <= button < 5:
            self._io().add_mouse_button_event(int(button), bool(down))

    def on_cursor_pos(self, x: float, y: float) -> None:
        self._io().add_mouse_pos_event(float(x), float(y))

    def on_scroll(self, dx: float, dy: float) -> None:
        self._io().add_mouse_wheel_event(float(dx), float(dy))

    def mouse_gone(self) -> None:
        """The cursor left ImGui's reach (captured for mouse-look, or outside the window):
        no hover, no held buttons."""
        io = self._io()
        io.add_mouse_pos_event(-3.4e38, -3.4e38)
        for b in range(3):
            io.add_mouse_button_event(b, False)

    @property
    def wants_mouse(self) -> bool:
        """The cursor is over (or dragging in) an ImGui window: clicks are the panel's."""
        return bool(self._io().want_capture_mouse)

    @property
    def wants_text(self) -> bool:
        """A text field has the keyboard focus: keys are typing, not walking."""
        return bool(self._io().want_text_input)

    # -- frame --------------------------------------------------------------------------------
    def new_frame(self, window_size: tuple[int, int], fb_size: tuple[int, int],
                  frame_s: float) -> None:
        io = self._io()
        w, h = max(1, int(window_size[0])), max(1, int(window_size[1]))
        io.display_size = self.imgui.ImVec2(w, h)
        io.display_framebuffer_scale = self.imgui.ImVec2(fb_size[0] / w, fb_size[1] / h)
        io.delta_time = min(max(float(frame_s), 1e-4), 1.0)
        self.imgui.new_frame()

    def render(self, fb_size: tuple[int, int]) -> int:
        """Finish the frame and draw it into the bound framebuffer (``fb_size`` pixels);
        returns the number of draw commands."""
        imgui = self.imgui
        imgui.set_current_context(self._context)
        imgui.render()
        data = imgui.get_draw_data()
        self._update_textures()
        fw, fh = int(fb_size[0]), int(fb_size[1])
        if fw <= 0 or fh <= 0:
            return 0
        ctx = self.ctx
        scale = data.framebuffer_scale
        off = data.display_pos
        ctx.viewport = (0, 0, fw, fh)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA
        self._program["u_display_size"].value = (float(data.display_size.x),
                                                  float(data.display_size.y))
        if "u_texture" in self._program:
            self._program["u_texture"].value = 0
        commands = 0
        try:
            for cmd_list in data.cmd_lists:
                self._upload(cmd_list)
                for cmd in cmd_list.cmd_buffer:
                    x0, y0, x1, y1 = cmd.clip_rect
                    x0, x1 = (x0 - off.x) * scale.x, (x1 - off.x) * scale.x
                    y0, y1 = (y0 - off.y) * scale.y, (y1 - off.y) * scale.y
                    if x1 <= x0 or y1 <= y0 or cmd.elem_count == 0:
                        continue
                    texture = self._textures.get(int(cmd.tex_ref.get_tex_id()))
                    if texture is None:
                        continue
                    texture.use(0)
                    ctx.scissor = (int(x0), int(fh - y1), int(x1 - x0), int(y1 - y0))
                    self._vao.render(ctx.TRIANGLES, vertices=int(cmd.elem_count),
                                     first=int(cmd.idx_offset))
                    commands += 1
        finally:
            ctx.scissor = None
            ctx.disable(ctx.BLEND)
        return commands

    def _upload(self, cmd_list) -> None:
        imgui = self.imgui
        vbytes = cmd_list.vtx_buffer.size() * imgui.VERTEX_SIZE
        ibytes = cmd_list.idx_buffer.size() * imgui.INDEX_SIZE
        for buf, nbytes, addr in ((self._vbo, vbytes, cmd_list.vtx_buffer.data_address()),
                                  (self._ibo, ibytes, cmd_list.idx_buffer.data_address())):
            if nbytes > buf.size:
                buf.orphan(max(nbytes, 2 * buf.size))
            if nbytes:
                buf.write(ctypes.string_at(addr, nbytes))

    def _update_textures(self) -> None:
        """ImGui 1.92's texture protocol: create, update or destroy the font atlas (and any
        other ImGui-owned texture) as ImGui asks."""
        imgui = self.imgui
        status = imgui.ImTextureStatus
        for tex in imgui.get_platform_io().textures:
            if tex.status == status.ok:
                continue
            if tex.status in (status.want_create, status.want_updates):
                pixels = np.ascontiguousarray(tex.get_pixels_array(), dtype=np.uint8)
                old = self._textures.pop(int(tex.tex_id), None) if tex.tex_id else None
                if old is not None and old.size == (tex.width, tex.height):
                    old.write(pixels.tobytes())      # whole-atlas re-upload: small, rare
                    texture = old
                else:
                    if old is not None:
                        old.release()
                    texture = self.ctx.texture((tex.width, tex.height), 4, pixels.tobytes())
                    texture.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
                    texture.repeat_x = texture.repeat_y = False
                self._textures[texture.glo] = texture
                tex.set_tex_id(texture.glo)
                tex.status = status.ok
            elif tex.status == status.want_destroy:
                texture = self._textures.pop(int(tex.tex_id), None)
                if texture is not None:
                    texture.release()
                tex.set_tex_id(0)
                tex.status = status.destroyed

    def release(self) -> None:
        """Free the GL objects and both contexts; safe to call twice."""
        if self.released:
            return
        self.released = True
        for texture in self._textures.values():
            texture.release()
        self._textures.clear()
        for obj in (self._vao, self._vbo, self._ibo, self._program):
            obj.release()
        from imgui_bundle import implot

        implot.destroy_context(self._plot_context)
        self.imgui.destroy_context(self._context)
