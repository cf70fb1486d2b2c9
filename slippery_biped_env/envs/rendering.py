"""Rendering the biped through MuJoCo: the same MJCF, posed from the hybrid simulator's state.

Friction patches are drawn on the ground as translucent blue strips (the more slippery, the more
opaque), and the stance foot carries a red marker while it slips. ``rgb_array`` uses an offscreen
``mujoco.Renderer`` (set ``MUJOCO_GL=egl`` on a machine without a display); ``human`` opens
Gymnasium's MuJoCo viewer window.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["BipedRenderer", "NoDisplay", "require_display"]

_NO_DISPLAY = (
    "render_mode='human' opens a window and needs a display ({why}); on a machine without one "
    "use render_mode='rgb_array' with MUJOCO_GL=egl (or osmesa), which renders offscreen"
)


class NoDisplay(RuntimeError):
    """Human rendering was asked for on a machine without a display."""


def require_display() -> None:
    """Raise :class:`NoDisplay` unless a window can be opened.

    Checked before any window is made: without a display GLFW fails an assertion inside the
    viewer and aborts the whole process, with no Python exception to catch.
    """
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise NoDisplay(_NO_DISPLAY.format(why="neither DISPLAY nor WAYLAND_DISPLAY is set"))
    try:
        import glfw
    except ImportError as error:  # (mujoco's viewer needs it)
        raise NoDisplay(_NO_DISPLAY.format(why=f"glfw cannot be imported: {error}")) from None
    if not glfw.init() or glfw.get_primary_monitor() is None:
        raise NoDisplay(_NO_DISPLAY.format(why="GLFW finds no monitor"))


_PATCH_RGBA = np.array([0.15, 0.45, 1.0, 0.0])
_SLIP_RGBA = np.array([0.9, 0.1, 0.1, 0.9])


class BipedRenderer:
    """Poses a copy of the model at q and renders it, with patches and a slip marker."""

    def __init__(self, model: mujoco.MjModel, render_mode: str, width: int, height: int):
        if render_mode not in ("human", "rgb_array"):
            raise ValueError(f"render_mode must be 'human' or 'rgb_array', not {render_mode!r}")
        self.model, self.render_mode = model, render_mode
        self.data = mujoco.MjData(model)
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
        self._offscreen: mujoco.Renderer | None = None
        self._viewer = None
        if render_mode == "rgb_array":
            self._offscreen = mujoco.Renderer(model, height=height, width=width)
        else:
            require_display()
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._viewer = MujocoRenderer(model, self.data, width=width, height=height)

    def render(
        self,
        q: np.ndarray,
        patches: Sequence[tuple[float, float, float]],
        slipping_foot: np.ndarray | None,
    ) -> np.ndarray | None:
        self.data.qpos[:] = q
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        markers = [self._patch(*patch) for patch in patches]
        if slipping_foot is not None:
            markers.append(
                {
                    "type": mujoco.mjtGeom.mjGEOM_SPHERE,
                    "size": np.array([0.03, 0.03, 0.03]),
                    "pos": np.array([slipping_foot[0], 0.0, slipping_foot[1] + 0.03]),
                    "rgba": _SLIP_RGBA,
                }
            )
        if self._offscreen is not None:
            self._offscreen.update_scene(self.data, camera=self.camera)
            scene = self._offscreen.scene
            for marker in markers:
                if scene.ngeom >= scene.maxgeom:
                    break
                mujoco.mjv_initGeom(
                    scene.geoms[scene.ngeom],
                    type=marker["type"],
                    size=marker["size"],
                    pos=marker["pos"],
                    mat=np.eye(3).ravel(),
                    rgba=marker["rgba"],
                )
                scene.ngeom += 1
            return self._offscreen.render()
        viewer = self._viewer._get_viewer("human")  # type: ignore[union-attr]
        for marker in markers:
            viewer.add_marker(**marker)
        self._viewer.render("human")  # type: ignore[union-attr]
        return None

    @staticmethod
    def _patch(x_start: float, x_end: float, mu: float) -> dict[str, object]:
        rgba = _PATCH_RGBA.copy()
        rgba[3] = float(np.clip(0.8 - 0.6 * mu, 0.15, 0.8))
        return {
            "type": mujoco.mjtGeom.mjGEOM_BOX,
            "size": np.array([(x_end - x_start) / 2, 0.35, 0.001]),
            "pos": np.array([(x_start + x_end) / 2, 0.0, 0.001]),
            "rgba": rgba,
        }

    def close(self) -> None:
        if self._offscreen is not None:
            self._offscreen.close()
            self._offscreen = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
