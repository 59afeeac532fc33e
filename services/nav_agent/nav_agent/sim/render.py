"""Headless rasterizer: moderngl on EGL, one pass writing colour, linear depth and category id.

One OpenGL context per process is shared by every renderer; each scene's vertex buffer is
uploaded once and kept in a small LRU cache.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np

from .errors import RendererUnavailableError

NEAR_PLANE_M = 0.02  # closer surfaces are clipped by the rasterizer (depth reads 0 there)
FAR_PLANE_M = 100.0
SCENE_BUFFER_CACHE = 16  # scenes whose vertex buffers stay on the GPU
EGL_PACKAGES_HINT = (
    "no headless OpenGL (EGL) context could be created; install the EGL and Mesa drivers, "
    "e.g. on Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri libegl-mesa0 libgl1 "
    "(software rendering: Mesa llvmpipe)"
)

_VERTEX_SHADER = """
#version 330
uniform mat4 u_view;
uniform mat4 u_proj;
in vec3 in_pos;
in vec3 in_color;
in int in_cat;
out vec3 v_color;
out float v_depth;
flat out int v_cat;
void main() {
    vec4 eye = u_view * vec4(in_pos, 1.0);
    v_depth = -eye.z;
    v_color = in_color;
    v_cat = in_cat;
    gl_Position = u_proj * eye;
}
"""

_FRAGMENT_SHADER = """
#version 330
in vec3 v_color;
in float v_depth;
flat in int v_cat;
layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_depth;
layout(location = 2) out int f_cat;
void main() {
    f_color = vec4(v_color, 1.0);
    f_depth = v_depth;
    f_cat = v_cat;
}
"""

_context_lock = threading.Lock()
_context = None


def gl_context():
    """The process-wide standalone EGL context (created on first use)."""
    global _context
    with _context_lock:
        if _context is None:
            try:
                import moderngl
            except ImportError as exc:  # pragma: no cover - moderngl is a dependency
                raise RendererUnavailableError(f"moderngl is not installed: {exc}") from exc
            try:
                _context = moderngl.create_standalone_context(backend="egl")
            except Exception as exc:
                raise RendererUnavailableError(f"{EGL_PACKAGES_HINT} (cause: {exc})") from exc
        return _context


def camera_rotation(heading: float, tilt: float) -> np.ndarray:
    """Camera-to-world rotation: yaw `heading` about +y (CCW from above), then pitch `tilt`
    about the camera's x axis (positive looks up). The camera looks along its -z."""
    ch, sh = math.cos(heading), math.sin(heading)
    ct, st = math.cos(tilt), math.sin(tilt)
    ry = np.array([[ch, 0, sh], [0, 1, 0], [-sh, 0, ch]])
    rx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    return ry @ rx


def view_matrix(eye: np.ndarray, heading: float, tilt: float) -> np.ndarray:
    rot = camera_rotation(heading, tilt)
    view = np.eye(4)
    view[:3, :3] = rot.T
    view[:3, 3] = -rot.T @ np.asarray(eye, dtype=np.float64)
    return view


def projection_matrix(width: int, height: int, hfov_deg: float) -> np.ndarray:
    tan_x = math.tan(math.radians(hfov_deg) / 2)
    tan_y = tan_x * height / width
    n, f = NEAR_PLANE_M, FAR_PLANE_M
    return np.array(
        [
            [1 / tan_x, 0, 0, 0],
            [0, 1 / tan_y, 0, 0],
            [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
            [0, 0, -1, 0],
        ]
    )


class Renderer:
    """Renders (rgb uint8 HxWx3, depth float32 HxW metres along the view axis, 0 = no surface,
    category int32 HxW) for a camera pose in a scene."""

    def __init__(self, width: int, height: int, hfov_deg: float) -> None:
        self.width, self.height, self.hfov_deg = width, height, hfov_deg
        ctx = gl_context()
        self._ctx = ctx
        self._program = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
        size = (width, height)
        self._color = ctx.renderbuffer(size, components=4)
        self._depth = ctx.renderbuffer(size, components=1, dtype="f4")
        self._cat = ctx.renderbuffer(size, components=1, dtype="i4")
        self._zbuf = ctx.depth_renderbuffer(size)
        self._fbo = ctx.framebuffer([self._color, self._depth, self._cat], self._zbuf)
        self._proj = projection_matrix(width, height, hfov_deg).astype("f4")
        self._program["u_proj"].write(self._proj.T.tobytes())
        self._buffers: OrderedDict[int, tuple[object, object, object]] = OrderedDict()

    def _vao(self, scene_id: int, vertices: np.ndarray, categories: np.ndarray):
        entry = self._buffers.get(scene_id)
        if entry is not None:
            self._buffers.move_to_end(scene_id)
            return entry[0]
        ctx = self._ctx
        vbo = ctx.buffer(np.ascontiguousarray(vertices, dtype="f4").tobytes())
        cbo = ctx.buffer(np.ascontiguousarray(categories, dtype="i4").tobytes())
        vao = ctx.vertex_array(
            self._program, [(vbo, "3f 3f", "in_pos", "in_color"), (cbo, "i", "in_cat")]
        )
        self._buffers[scene_id] = (vao, vbo, cbo)
        while len(self._buffers) > SCENE_BUFFER_CACHE:
            _, (old_vao, old_vbo, old_cbo) = self._buffers.popitem(last=False)
            for res in (old_vao, old_vbo, old_cbo):
                res.release()  # type: ignore[attr-defined]
        return vao

    def render(
        self,
        scene_id: int,
        vertices: np.ndarray,
        categories: np.ndarray,
        eye: np.ndarray,
        heading: float,
        tilt: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        import moderngl

        ctx = self._ctx
        vao = self._vao(scene_id, vertices, categories)
        self._fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self._fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self._program["u_view"].write(view_matrix(eye, heading, tilt).astype("f4").T.tobytes())
        vao.render(moderngl.TRIANGLES)
        w, h = self.width, self.height
        rgb = np.frombuffer(self._fbo.read(components=3, attachment=0), np.uint8)
        depth = np.frombuffer(self._fbo.read(components=1, attachment=1, dtype="f4"), np.float32)
        cat = np.frombuffer(self._fbo.read(components=1, attachment=2, dtype="i4"), np.int32)
        rgb = rgb.reshape(h, w, 3)[::-1]
        depth = depth.reshape(h, w)[::-1]
        cat = cat.reshape(h, w)[::-1]
        return np.ascontiguousarray(rgb), np.ascontiguousarray(depth), np.ascontiguousarray(cat)

    def forget(self, scene_id: int) -> None:
        entry = self._buffers.pop(scene_id, None)
        if entry is not None:
            for res in entry:
                res.release()  # type: ignore[attr-defined]


_renderers: dict[tuple[int, int, float], Renderer] = {}


def get_renderer(width: int, height: int, hfov_deg: float) -> Renderer:
    key = (width, height, float(hfov_deg))
    with _context_lock:
        renderer = _renderers.get(key)
    if renderer is None:
        renderer = Renderer(width, height, hfov_deg)
        with _context_lock:
            _renderers[key] = renderer
    return renderer
