"""Evaluate checkpoints with the paper's protocol; writes results.json, report.md and plots to one folder.

    python recipes/evaluate.py ckpt_a.pt ckpt_b.pt --names dreamwaqpp dreamwaq --robots 64 --out-dir eval/
    python recipes/evaluate.py CKPT --sets locomotion stairs_10_15 --robots 256
    python recipes/evaluate.py CKPT CKPT --names raw ema --weights raw ema     # a run's iterate against its average

Sets: ``locomotion`` (flat, rough: falls and tracking), ``stair_sweep`` (success against rise, runs 0.3 / 0.6 m),
``ablation`` (stairs-easy, stairs-hard, discrete, 20 s), ``stairs_10_15`` (10 and 15 cm stairs; ``stairs_10``: the
10 cm flight alone, for many checkpoints; ``stairs_10_20``: 10, 15 and 20 cm, 0.3 m runs), ``estimation`` (stairs
with rises in [0.1, 0.3] m at 0.5 m/s for 5 s), ``failures`` (white noise, missing, frozen, calibration
error on 10 cm stairs), ``sensor_swap`` (spinning and non-repetitive LiDAR patterns, zero-shot). Deterministic for a
seed. The paper uses 1,000 robots; the default (64) finishes in minutes on 2 cores. ``--physics`` (default: both):
``randomized`` keeps the training's physics randomization (payload, gains, motor strength, CoM, friction 0.2-1.25;
no pushes), ``nominal`` the model's own values; with both, each goes to its own subfolder (``nominal/``,
``randomized/``) and the top-level ``report.md`` holds the two, labelled. The robots start on a line across the tile
with headings ~ U(-0.15, 0.15) rad and joints at the default pose + N(0, 0.02^2) rad (``--start-yaw``,
``--start-joint-noise``; 0 and 0: all heading +x in the default pose, so under nominal physics near-copies of one
robot). ``--latent`` adds the latent analysis: PaCMAP embeddings of z^p, z^e, z^pe per terrain, z^p-z^e
correlation heatmaps, latent modulation.
``--videos`` adds a clip per checkpoint and scenario (``videos/<name>_<scenario>.mp4`` under each physics' folder,
linked from ``report.md``): the first ``--video-robots`` robots of the scenario side by side, falls included.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dwqpp.evaluation.video import headless_gl

headless_gl()                                     # --videos renders offscreen: before mujoco is imported

import torch  # noqa: E402

from dwqpp.evaluation.protocol import SETS, evaluate  # noqa: E402
from dwqpp.evaluation.report import write_combined, write_physics  # noqa: E402
from dwqpp.evaluation.runner import PHYSICS  # noqa: E402
from dwqpp.evaluation.scenarios import add_start_flags, parsed_starts  # noqa: E402
from dwqpp.training.checkpoint import WEIGHTS, WEIGHTS_HELP, read_policy  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", type=Path, nargs="+")
    p.add_argument("--names", nargs="*", default=None)
    p.add_argument("--sets", nargs="*", choices=sorted(SETS), default=["locomotion", "stairs_10_15"])
    p.add_argument("--robots", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--out-dir", type=Path, default=Path("eval"))
    p.add_argument("--physics", choices=[*PHYSICS, "both"], default="both",
                   help="randomized: the training's physics ranges (no pushes); nominal: the model's values")
    add_start_flags(p)
    p.add_argument("--latent", action="store_true", help="also the latent analysis (PaCMAP, correlation, modulation)")
    p.add_argument("--videos", action="store_true", help="also a clip per checkpoint and scenario (videos/*.mp4, "
                   "linked from report.md): its first --video-robots robots side by side, falls included")
    p.add_argument("--video-robots", type=int, default=3)
    p.add_argument("--weights", nargs="+", choices=WEIGHTS, default=["auto"],
                   help=WEIGHTS_HELP + "; one value for every checkpoint, or one per checkpoint (so one call compares "
                   "a file's iterate and its average: CKPT CKPT --names raw ema --weights raw ema)")
    a = p.parse_args()
    if not 1 <= a.robots <= 4096:
        raise SystemExit(f"--robots must be in [1, 4096], got {a.robots}")
    starts = parsed_starts(a)
    if a.videos and not 1 <= a.video_robots <= min(a.robots, 8):
        raise SystemExit(f"--video-robots must be in [1, min(--robots, 8)], got {a.video_robots}")
    names = a.names or [c.name if c.is_dir() else (c.parent.name or c.stem) for c in a.checkpoints]  # run folders too
    if not a.names and len(set(names)) != len(names):       # files of one folder: name them by folder and file
        names = [f"{c.parent.name}/{c.stem}" if c.parent.name else c.stem for c in a.checkpoints]
    if len(names) != len(a.checkpoints):
        raise SystemExit(f"--names needs one name per checkpoint ({len(a.checkpoints)}), got {len(names)}")
    weights = a.weights * len(a.checkpoints) if len(a.weights) == 1 else a.weights
    if len(weights) != len(a.checkpoints):
        raise SystemExit(f"--weights needs one value, or one per checkpoint ({len(a.checkpoints)}), got {len(weights)}")
    if len(set(names)) != len(names):
        raise SystemExit(f"--names must be distinct (a checkpoint given twice needs two names), got {names}")
    missing = [str(c) for c in a.checkpoints if not c.exists()]
    if missing:
        raise SystemExit(f"checkpoints do not exist: {missing}")
    try:                                          # each checkpoint read once: (model state, config, which weights)
        loaded = {n: read_policy(c, w) for n, c, w in zip(names, a.checkpoints, weights, strict=True)}
    except ValueError as e:                       # --weights ema on a checkpoint without an average
        raise SystemExit(str(e)) from None
    torch.set_num_threads(a.torch_threads)
    a.out_dir.mkdir(parents=True, exist_ok=True)
    command = "python recipes/evaluate.py " + " ".join(sys.argv[1:])
    physics = list(PHYSICS) if a.physics == "both" else [a.physics]
    by_physics, reports = {}, []
    for ph in physics:
        out = a.out_dir / ph if len(physics) > 1 else a.out_dir
        out.mkdir(parents=True, exist_ok=True)
        by_physics[ph] = evaluate(loaded, a.sets, robots=a.robots, seed=a.seed, physics=ph, starts=starts,
                                  latent_dir=out if a.latent else None,
                                  video_dir=out / "videos" if a.videos else None, video_robots=a.video_robots)
        reports.append(write_physics(by_physics[ph], out, command, _video_links(by_physics[ph], out, a.out_dir)))
    if len(physics) > 1:                          # one report and one file with both, each labelled by its physics
        write_combined(by_physics, reports, a.out_dir)
    print(f"wrote {a.out_dir / 'results.json'} and {a.out_dir / 'report.md'}"
          + (f" (both physics; each alone in {', '.join(str(a.out_dir / p) for p in physics)})"
             if len(physics) > 1 else ""))


def _video_links(results: dict, out: Path, top: Path) -> str:
    """A report section linking each clip, relative to the top-level report."""
    videos = results.get("videos", {})
    if not videos:
        return ""
    lines = ["", f"### Videos ({results['physics']} physics)", ""]
    for name, clips in videos.items():
        links = ", ".join(f"[{sc}]({(out / rel).relative_to(top)})" for sc, rel in clips.items())
        lines.append(f"- {name}: {links}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
