"""An MP4 of rollouts side by side, rendered by MuJoCo (``render_mode="rgb_array"``).

Rendering needs an OpenGL backend; on a machine without a display ``eval.py`` sets
``MUJOCO_GL=egl`` (``osmesa`` is the software fallback). Frames are encoded with imageio's FFmpeg
plugin (the ``video`` extra: ``imageio-ffmpeg`` ships the ffmpeg binary) into a temporary file,
moved into place when complete. Each panel is captioned with its policy, gait, controller, mu
and the time of the frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slippery_biped_env.evaluation.results import atomic_path
from slippery_biped_env.evaluation.rollouts import Rollout

__all__ = ["caption", "check_rendering", "panels", "video_available", "write_video"]


def video_available() -> str | None:
    """None when video can be written, else what is missing (checked before any work)."""
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return "--video needs imageio and imageio-ffmpeg: pip install -e '.[video]'"
    return check_rendering()


def check_rendering() -> str | None:
    """None when MuJoCo can render offscreen here, else the problem."""
    import mujoco

    from slippery_biped_env.model import load_model

    try:
        renderer = mujoco.Renderer(load_model("amber3m"), height=8, width=8)
    except Exception as error:  # any backend failure: report it, do not crash later
        return (
            f"--video: MuJoCo cannot render ({error}); set MUJOCO_GL=egl (GPU or Mesa EGL) or "
            "MUJOCO_GL=osmesa (software)"
        )
    renderer.close()
    return None


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` written on a dark band along its top edge."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.ascontiguousarray(frame[..., :3]))
    draw = ImageDraw.Draw(image)
    *_, bottom = draw.textbbox((6, 4), text)
    draw.rectangle((0, 0, image.width, bottom + 4), fill=(20, 20, 20))
    draw.text((6, 4), text, fill=(255, 255, 255))
    return np.asarray(image)


def panels(rollouts: list[Rollout], index: int, fps: float) -> np.ndarray:
    """Frame ``index`` of the video: each rollout's frame, captioned with its label and time,
    side by side (one that ended early holds its last frame)."""
    frames = []
    for rollout in rollouts:
        k = min(index, len(rollout.frames) - 1)
        time = rollout.frame_time_s[k] if rollout.frame_time_s else k / fps
        frames.append(caption(rollout.frames[k], f"{rollout.label}, t = {time:.2f} s"))
    return np.concatenate(frames, axis=1)


def write_video(path: Path, rollouts: list[Rollout], fps: float) -> Path:
    """Tile each rollout's frames side by side (:func:`panels`) into an MP4 at ``fps``."""
    import imageio.v2 as imageio

    if not rollouts or not all(r.frames for r in rollouts):
        raise ValueError("every rollout needs rendered frames (record with render_every > 0)")
    length = max(len(r.frames) for r in rollouts)
    with atomic_path(path) as temporary:
        writer = imageio.get_writer(
            temporary,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            quality=7,
            macro_block_size=8,
        )
        try:
            for index in range(length):
                writer.append_data(panels(rollouts, index, fps))
        finally:
            writer.close()
    return path
