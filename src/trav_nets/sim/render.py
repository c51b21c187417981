"""Offscreen camera rendering (RGB and metric depth) through MuJoCo's OpenGL renderer.

MuJoCo picks its OpenGL platform from ``MUJOCO_GL`` when it is first imported. We prefer
EGL (works headless with Mesa's llvmpipe, no GPU needed) and fall back to OSMesa.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from trav_nets.sim.model import GROUP_COLLISION_TERRAIN, BuiltModel

_BACKENDS = ("egl", "osmesa")


def select_gl_backend() -> str:
    """Set ``MUJOCO_GL`` (before mujoco is imported) to the first backend that works here."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    os.environ["MUJOCO_GL"] = "egl"
    return "egl"


class RenderError(RuntimeError):
    pass


class Camera:
    """Renders the rover's front camera: RGB and depth from one OpenGL pass.

    Args:
        built: compiled model.
        data: the simulation's ``MjData`` (drives the render model's scene).
        width, height: image size, pixels.
        depth: also read metric depth (z along the optical axis, metres; 0 = no return).
        rng: random generator for lighting flicker and exposure changes (non-uniform lighting).
    """

    def __init__(
        self,
        built: BuiltModel,
        data: Any,
        width: int,
        height: int,
        depth: bool,
        rng: np.random.Generator,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.built = built
        self.data = data
        self.depth = depth
        self.rng = rng
        self.width, self.height = width, height
        self.model = built.render_model()
        try:
            self._gl = mujoco.GLContext(max(width, 64), max(height, 64))
            self._gl.make_current()
            self._con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        except Exception as err:  # the GL platform is only tried here
            backend = os.environ.get("MUJOCO_GL", "<unset>")
            raise RenderError(
                f"could not create an offscreen OpenGL context with MUJOCO_GL={backend}: {err}. "
                "Set MUJOCO_GL=egl (Mesa's EGL, no GPU needed) or MUJOCO_GL=osmesa "
                "(after `apt-get install -y libosmesa6`), or simulate without the camera (camera=false)."
            ) from err
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(self.model, maxgeom=max(1000, 2 * self.model.ngeom))
        self._option = mujoco.MjvOption()
        self._option.geomgroup[GROUP_COLLISION_TERRAIN] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "front")
        self._perturb = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._zbuf = np.empty((height, width), np.float32)
        extent = self.model.stat.extent
        self.near_m = float(self.model.vis.map.znear * extent)
        self.far_m = float(self.model.vis.map.zfar * extent)
        self._nonuniform = built.lighting.mode == "nonuniform"
        self._sun = built.sun_light
        self._sun_base = self.model.light_diffuse[self._sun].copy()
        self._sun_gain = 1.0
        self._exposure = 1.0

    def _vary_light(self) -> float:
        """Random walk of sun intensity (passing clouds) and of the auto-exposure gain."""
        if not self._nonuniform:
            return 1.0
        self._sun_gain = float(np.clip(self._sun_gain + self.rng.normal(0, 0.12), 0.45, 1.25))
        self.model.light_diffuse[self._sun] = self._sun_base * self._sun_gain
        self._exposure = float(
            np.clip(0.7 * self._exposure + 0.3 * self.rng.uniform(0.7, 1.35), 0.6, 1.5)
        )
        return self._exposure

    def linear_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """Metric depth from the reversed-Z depth buffer of a perspective camera (0 where nothing is hit)."""
        zn, zf = np.float32(self.near_m), np.float32(self.far_m)
        c = np.float32(-0.5) * (-(zf + zn) / (zf - zn)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * zf * zn) / (zf - zn))
        depth = (d / (zbuf.astype(np.float64) + c)).astype(np.float32)
        depth[zbuf <= 0.0] = 0.0
        depth[depth >= 0.999 * zf] = 0.0
        return depth

    def render(self) -> tuple[np.ndarray, np.ndarray | None]:
        """One frame: RGB (H, W, 3) uint8 and depth (H, W) float32 metres, or None without depth."""
        mj = self._mj
        exposure = self._vary_light()
        self._gl.make_current()
        mj.mjv_updateScene(
            self.model,
            self.data,
            self._option,
            self._perturb,
            self._cam,
            mj.mjtCatBit.mjCAT_ALL.value,
            self._scene,
        )
        mj.mjr_render(self._rect, self._scene, self._con)
        mj.mjr_readPixels(self._rgb, self._zbuf if self.depth else None, self._rect, self._con)
        rgb = np.flipud(self._rgb)
        if exposure != 1.0:
            rgb = np.clip(rgb.astype(np.float32) * exposure, 0, 255).astype(np.uint8)
        else:
            rgb = rgb.copy()
        depth = self.linear_depth(np.flipud(self._zbuf)) if self.depth else None
        return rgb, depth

    def close(self) -> None:
        if self._con is not None:
            self._gl.make_current()
            self._con.free()
            self._con = None
            self._gl.free()
