"""The evaluation protocol: named scenario sets and the loop that runs checkpoints through them.

``recipes/evaluate.py`` (one call, several checkpoints) and ``recipes/seeds.py`` (one config, several seeds) both
run it. Deterministic for a seed on one MuJoCo version: action and latent means, v_hat from the estimator.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from tqdm import tqdm

from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.latent_report import analyze_latents
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.evaluation.scenarios import protocol_starts
from dwqpp.evaluation.video import ScenarioClip
from dwqpp.training.config import TrainCfg

SETS = {
    "locomotion": lambda: [S.flat(), S.rough()],
    "stair_sweep": S.stair_sweep,
    "ablation": S.ablation_table,
    "stairs_10_15": lambda: [S.linear_stairs(0.10), S.linear_stairs(0.15)],
    "stairs_10_20": lambda: [S.linear_stairs(r) for r in (0.10, 0.15, 0.20)],
    "stairs_10": lambda: [S.linear_stairs(0.10)],
    "estimation": lambda: [dataclasses.replace(S.linear_stairs(r, vx=0.5, seconds=5.0), name=f"est_rise{r:.2f}")
                           for r in (0.1, 0.2, 0.3)],
    "failures": lambda: S.failure_set(S.linear_stairs(0.10)),
    "sensor_swap": lambda: [dataclasses.replace(S.linear_stairs(0.10), name=f"stairs_0.10_{k}", sensor=k)
                            for k in ("depth_camera", "spinning_lidar", "livox")],
}


def evaluate(loaded: dict[str, tuple[dict, TrainCfg, str]], set_names: list[str], *, robots: int, seed: int,
             physics: str = "randomized", starts: dict[str, float] | None = None, latent_dir: Path | None = None,
             video_dir: Path | None = None, video_robots: int = 3) -> dict:
    """Every scenario of the named sets for every checkpoint under ``physics``: the dict of ``results.json``.

    ``loaded``: name -> (model state, config, which weights), as :func:`~dwqpp.training.checkpoint.read_policy`
    returns them. ``starts``: the spread of the robots' starts (:func:`~dwqpp.evaluation.scenarios.protocol_starts`,
    default the protocol's), recorded in the results. ``latent_dir``: also the latent analysis, written there (one
    folder per checkpoint). ``video_dir``: also a clip per checkpoint and scenario of its first ``video_robots``
    robots, side by side (``<name>_<scenario>.mp4``; falls included), listed in ``results["videos"]``.
    """
    sets = {s: SETS[s]() for s in set_names}
    starts = protocol_starts() if starts is None else starts
    results = {"robots": robots, "seed": seed, "physics": physics, "starts": starts, "checkpoints": {},
               "weights": {n: label for n, (_, _, label) in loaded.items()},
               "sets": {k: [sc.name for sc in v] for k, v in sets.items()}}
    scenarios: dict[str, S.Scenario] = {}      # sets share scenarios (failures and stairs_10_15: the 10 cm flight);
    for v in sets.values():                     # results are keyed by scenario name, so each one runs once
        for sc in v:
            scenarios.setdefault(sc.name, sc)
    jobs = [(n, sc) for n in loaded for sc in scenarios.values()]
    cache: dict[str, tuple] = {}
    for name, sc in tqdm(jobs, desc=f"evaluate ({physics} physics)"):
        if name not in cache:
            state, cfg, _ = loaded[name]
            cache[name] = (cfg, checkpoint_policy(cfg, state))
        cfg, policy = cache[name]
        clip = ScenarioClip(name, min(video_robots, robots)) if video_dir is not None else None
        res = run_scenario(cfg, policy, sc, num_robots=robots, seed=seed, physics=physics, starts=starts,
                           on_step=clip)
        results["checkpoints"].setdefault(name, {})[sc.name] = res["summary"]
        if clip is not None and video_dir is not None:
            path = clip.write(video_dir / f"{name.replace('/', '_')}_{sc.name}.mp4")
            results.setdefault("videos", {}).setdefault(name, {})[sc.name] = str(path.relative_to(video_dir.parent))
    if latent_dir is not None:
        for name, (state, cfg, _) in loaded.items():
            sub = latent_dir / f"latent_{name}"
            sub.mkdir(parents=True, exist_ok=True)
            results.setdefault("latent", {})[name] = analyze_latents(cfg, state, robots=min(robots, 64), seed=seed,
                                                                     out_dir=sub, physics=physics, starts=starts)
    return results
