"""Cost of the videos: MuJoCo offscreen rendering per frame (one robot, the stairs scene) and encoding.

    MUJOCO_GL=egl python benchmarks/render.py            # sizes 480 x 360 (play's default) and 320 x 240 (clips)

Renders a standing Go1 at the foot of the evaluation's 10 cm flight (the released policy is not needed) ``--frames``
times per size with :class:`dwqpp.evaluation.video.RobotCamera`, overlay included, then encodes the frames to MP4
and GIF; prints milliseconds per frame for each step.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from dwqpp.evaluation.video import CameraCfg, RobotCamera, headless_gl, write_video

headless_gl()

import torch  # noqa: E402

from dwqpp.evaluation import scenarios as S  # noqa: E402
from dwqpp.evaluation.runner import scenario_env  # noqa: E402
from dwqpp.training.build import quadruped  # noqa: E402
from dwqpp.training.config import TrainCfg  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=100)
    a = p.parse_args()
    torch.set_num_threads(1)
    cfg = TrainCfg()
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, nthread=1))
    env = scenario_env(cfg, S.linear_stairs(0.10), num_robots=1, seed=0, physics="nominal")
    td = env.reset()
    base = quadruped(env)
    print(f"{'size':>10} {'render + overlay':>17} {'mp4 encode':>11} {'gif encode':>11}   [ms per frame]")
    for w, h in ((480, 360), (320, 240)):
        cam = RobotCamera(base, CameraCfg(width=w, height=h))
        cam.render(0, ["warm-up"])
        t0 = time.perf_counter()
        frames = [cam.render(0, ["DreamWaQ++  t = 0.0 s", f"frame {k}"]) for k in range(a.frames)]
        render = (time.perf_counter() - t0) / a.frames
        cam.close()
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            write_video(Path(d) / "a.mp4", frames, 25)
            mp4 = (time.perf_counter() - t0) / a.frames
            t0 = time.perf_counter()
            write_video(Path(d) / "a.gif", frames, 25)
            gif = (time.perf_counter() - t0) / a.frames
        print(f"{w:>4} x {h:<4} {render * 1e3:>17.1f} {mp4 * 1e3:>11.1f} {gif * 1e3:>11.1f}")
    del td


if __name__ == "__main__":
    main()
