# pyright: reportAttributeAccessIssue=false
# (mujoco is a C extension without type information)
"""Videos of robots in a :class:`~dwqpp.envs.quadruped.QuadrupedEnv`: MuJoCo's offscreen renderer, headless.

:class:`RobotCamera` renders one simulation of the batch (the robot's geometry, the terrain with every box, a camera
that follows the robot) from the env's current state, with a text overlay; :func:`tile` puts frames side by side;
:func:`write_video` encodes ``.mp4`` (imageio-ffmpeg) or ``.gif`` (Pillow). Rendering needs an OpenGL backend:
without a display set ``MUJOCO_GL=egl`` (or ``osmesa``) before mujoco is imported; :func:`headless_gl` does it
for the recipes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dwqpp import keys

FORMATS = (".mp4", ".gif")


def headless_gl() -> None:
    """Choose EGL for MuJoCo's renderer when there is no display and no backend was chosen (before mujoco loads)."""
    if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl"


@dataclass(frozen=True, kw_only=True)
class CameraCfg:
    """A camera that follows a robot's base from the side and a little above."""

    width: int = 480                  # frame size [px]
    height: int = 360
    distance: float = 2.5             # from the base [m]
    azimuth: float = 70.0             # [deg]: 90 is a side view from -y (+x to the right), less looks ahead
    elevation: float = -18.0          # [deg]

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 3840 and 16 <= self.height <= 2160):
            raise ValueError(f"frame size must be within 16-3840 x 16-2160 px, got {self.width} x {self.height}")
        if not 0.3 <= self.distance <= 50.0:
            raise ValueError(f"distance must be in [0.3, 50] m, got {self.distance}")


class RobotCamera:
    """Renders robot ``i`` of a QuadrupedEnv's batch from its current state.

    The scene is :func:`~dwqpp.evaluation.scene_view.render_model`: the env's robot and terrain with every terrain
    box, so each robot is drawn on the whole course.

    Args:
        env: the base env (``make_env(...).base_env``).
        cfg: camera and frame size.
    """

    def __init__(self, env, cfg: CameraCfg | None = None) -> None:
        import mujoco

        from dwqpp.evaluation.scene_view import BodyPoses, render_model

        self.env, self.cfg = env, cfg if cfg is not None else CameraCfg()
        self.model = render_model(env)
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, self.cfg.width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, self.cfg.height)
        self.poses = BodyPoses(self.model)
        try:
            self.renderer = mujoco.Renderer(self.model, self.cfg.height, self.cfg.width)
        except Exception as e:       # no display and no headless backend: GLFW, EGL or OSMesa errors
            raise RuntimeError(f"MuJoCo could not open an OpenGL context ({type(e).__name__}: {e}); without a "
                               "display set MUJOCO_GL=egl (or MUJOCO_GL=osmesa) before running") from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth = self.cfg.distance, self.cfg.azimuth
        self.camera.elevation = self.cfg.elevation

    def render(self, i: int, lines: Sequence[str] = ()) -> np.ndarray:
        """Frame of robot ``i`` now, [H, W, 3] uint8, with ``lines`` of text in the top-left corner."""
        self.poses(self.env.sim.qpos()[i].double().cpu().numpy())
        self.camera.lookat[:] = self.poses.data.qpos[:3]
        self.renderer.update_scene(self.poses.data, self.camera)
        return overlay(self.renderer.render(), lines)

    def close(self) -> None:
        self.renderer.close()


class ScenarioClip:
    """An ``on_step`` hook of :func:`~dwqpp.evaluation.runner.run_scenario` that films its first robots.

    Every ``every``-th control step (25 fps at the 50 Hz control rate) it renders robots ``0..robots-1`` side by side
    with the checkpoint's name, the time, the command and the forward velocity; :meth:`write` encodes the clip.
    """

    def __init__(self, name: str, robots: int, cfg: CameraCfg | None = None, every: int = 2) -> None:
        self.name, self.robots, self.every = name, robots, every
        self.cfg = cfg if cfg is not None else CameraCfg(width=320, height=240)
        self.camera: RobotCamera | None = None
        self.frames: list[np.ndarray] = []
        self.dt = 0.02

    def __call__(self, env, td, t: int) -> None:
        if t % self.every:
            return
        if self.camera is None:
            self.camera, self.dt = RobotCamera(env, self.cfg), env.dt
        self.frames.append(tile([self.camera.render(i, caption(self.name, td, i, t * self.dt, env))
                                 for i in range(self.robots)]))

    def write(self, path: Path) -> Path:
        if self.camera is not None:
            self.camera.close()
        return write_video(path, self.frames, fps=1.0 / (self.every * self.dt))


def caption(name: str, td, i: int, t: float, env=None) -> list[str]:
    """Overlay lines of robot ``i``: the label and time, the command, the true and the estimated forward velocity,
    and (given the base env) the base height above the ground at the spawn point."""
    v = float(td[keys.BASE_LIN_VEL][i, 0])
    v_hat = float(td[keys.V_HAT][i, 0]) if keys.V_HAT in td.keys() else float("nan")
    lines = [f"{name}  robot {i}  t = {t:4.1f} s", f"command {float(td[keys.COMMAND][i, 0]):.2f} m/s",
             f"v {v:+.2f}  v_hat {v_hat:+.2f} m/s"]
    if env is not None:
        lines[1] += f"   base z {float(env.sim.qpos()[i, 2]):.2f} m"
    return lines


def overlay(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """``frame`` [H, W, 3] uint8 with ``lines`` written top-left on a dark band (Pillow's default font)."""
    if not lines:
        return frame
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    band = 6 + 12 * len(lines)
    draw.rectangle((0, 0, img.width, band), fill=(20, 20, 20))
    for k, text in enumerate(lines):
        draw.text((6, 3 + 12 * k), text, fill=(240, 240, 240))
    return np.asarray(img)


def tile(frames: Sequence[np.ndarray]) -> np.ndarray:
    """Frames of one size side by side, [H, sum W, 3]."""
    if len({f.shape for f in frames}) != 1:
        raise ValueError(f"frames to tile must have one shape, got {[f.shape for f in frames]}")
    return np.concatenate(list(frames), axis=1)


def write_video(path: Path, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Encode ``frames`` ([H, W, 3] uint8 each) to ``path``: ``.mp4`` (H.264 via imageio-ffmpeg) or ``.gif``."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"video file {path} must end in one of {FORMATS}")
    if not frames:
        raise ValueError(f"no frames to write to {path}")
    if not 1.0 <= fps <= 120.0:
        raise ValueError(f"fps must be in [1, 120], got {fps}")
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    stack = np.stack([np.asarray(f, dtype=np.uint8) for f in frames])          # [T, H, W, 3]
    if path.suffix == ".gif":
        imageio.mimwrite(path, list(stack), format="GIF", duration=1000.0 / fps, loop=0)
    else:
        h, w = stack.shape[1:3]
        stack = stack[:, : h - h % 2, : w - w % 2]                             # H.264 wants even sizes
        imageio.mimwrite(path, list(stack), format="FFMPEG", fps=fps, codec="libx264", macro_block_size=2,
                         quality=7)
    return path
