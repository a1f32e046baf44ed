"""Evaluation scenarios: a terrain tile, fixed forward commands, a duration and a goal line (paper protocol)."""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass

from dwqpp.envs.terrain_tiles import TileParams

RUN_MARGIN = 1.2      # a tile's half-width must hold 1.2x the distance at the commanded speed

# Where the protocol's robots start: on a line across the tile, headings ~ U(-START_YAW, START_YAW) [rad], joints at
# the default pose + N(0, START_JOINT_NOISE^2) [rad], as the sim-to-sim bridge's runs (recipes/deploy_sim.py). The
# spread makes the robots of a scenario distinct trials under nominal physics too, where the physics, the sensors and
# the deterministic policy are otherwise the same for every robot. Results written before the spread have none
# (``starts`` missing: line starts, heading +x, default pose).
START_YAW, START_JOINT_NOISE = 0.15, 0.02
LINE_STARTS = {"yaw": 0.0, "joint_noise": 0.0}


def protocol_starts(start_yaw: float = START_YAW, start_joint_noise: float = START_JOINT_NOISE) -> dict[str, float]:
    """The starts' spread as ``results.json`` records it; raises on a spread outside [0, pi] / [0, 0.5] rad."""
    if not 0.0 <= start_yaw <= math.pi or not 0.0 <= start_joint_noise <= 0.5:
        raise ValueError(f"start yaw must be in [0, pi] rad and start joint noise in [0, 0.5] rad, got {start_yaw} "
                         f"and {start_joint_noise}")
    return {"yaw": float(start_yaw), "joint_noise": float(start_joint_noise)}


def add_start_flags(parser: argparse.ArgumentParser) -> None:
    """``--start-yaw`` and ``--start-joint-noise`` (the protocol's spread by default), for the recipes that evaluate."""
    parser.add_argument("--start-yaw", type=float, default=START_YAW, help="start headings ~ U(-s, s) [rad]")
    parser.add_argument("--start-joint-noise", type=float, default=START_JOINT_NOISE,
                        help="start joints: default pose + N(0, s^2) [rad]")


def parsed_starts(args: argparse.Namespace) -> dict[str, float]:
    """:func:`protocol_starts` of the flags of :func:`add_start_flags`; a spread out of bounds exits naming them."""
    try:
        return protocol_starts(args.start_yaw, args.start_joint_noise)
    except ValueError as e:
        raise SystemExit(f"--start-yaw / --start-joint-noise: {e}") from None


def start_flags(starts: dict[str, float]) -> str:
    """A spread of starts as the flags of :func:`add_start_flags`."""
    return f"--start-yaw {starts['yaw']:g} --start-joint-noise {starts['joint_noise']:g}"


def describe_starts(starts: dict[str, float]) -> str:
    """The reports' sentence for a spread of starts."""
    if starts == LINE_STARTS:
        return ("Starts: on a line across the tile, all heading +x in the default pose (under nominal physics the "
                "robots of a scenario are then near-copies).")
    yaw, noise = starts["yaw"], starts["joint_noise"]
    return ("Starts: on a line across the tile, " + (f"headings ~ U(-{yaw:g}, {yaw:g}) rad" if yaw else "heading +x")
            + ", joints at the default pose" + (f" + N(0, {noise:g}^2) rad." if noise else "."))


def starts_of(results: dict) -> dict[str, float]:
    """The starts a ``results.json`` (one physics', or the combined file's first) was evaluated from."""
    if "starts" not in results and isinstance(results.get("physics"), dict):
        results = next(iter(results["physics"].values()), {})
    return results.get("starts", LINE_STARTS)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """Robots spawn on a line across the tile centre heading about +x (the protocol's spread of starts:
    :data:`START_YAW`), get vx, turn to and hold heading +x, and walk for ``seconds``.

    ``goal_x`` is the distance along +x from the spawn line whose crossing counts as success (None: no goal).
    """

    name: str
    tile: TileParams
    vx: float = 0.6                    # commanded forward speed [m/s]
    vx_max: float | None = None        # robots get vx spread evenly over [vx, vx_max] instead (locomotion checks)
    seconds: float = 20.0
    goal_x: float | None = None        # success line [m from the tile centre]
    goal_seconds: float = 10.0         # the goal must be reached within this time [s]
    failure: str = "none"              # exteroception failure mode (transforms/failures.py) or "none"
    sensor: str = "depth_camera"       # sensor swap: depth_camera | spinning_lidar | livox
    tile_size: float = 16.0            # one square tile, the robots start at its centre [m]

    def __post_init__(self) -> None:
        if not (0.0 <= self.vx <= 3.0):
            raise ValueError(f"vx must be in [0, 3] m/s, got {self.vx}")
        if self.vx_max is not None and not (self.vx <= self.vx_max <= 3.0):
            raise ValueError(f"vx_max must be in [vx={self.vx}, 3] m/s, got {self.vx_max}")
        if not (0.1 <= self.seconds <= 120.0):
            raise ValueError(f"seconds must be in [0.1, 120], got {self.seconds}")
        top_speed = max(self.vx, self.vx_max or 0.0)
        reach = RUN_MARGIN * top_speed * self.seconds
        if self.tile_size / 2 < reach:     # past the tile (and its border) the terrain ends: a walker drops off it
            raise ValueError(f"tile_size must be >= {2 * reach:.1f} m for vx up to {top_speed} m/s over "
                             f"{self.seconds} s (robots start at the centre), got {self.tile_size}")


def linear_stairs(rise: float, run: float = 0.3, *, vx: float = 0.6, seconds: float = 10.0) -> Scenario:
    """A straight flight up along +x (paper: stair-climb success figure); success = on the last stair in 10 s."""
    steps = 10 if run <= 0.3 else 5
    tile = TileParams(kind="linear_stairs", step_rise=rise, step_run=run, num_steps=steps, start_offset=1.0)
    last_edge = tile.start_offset + (steps - 1) * run
    return Scenario(name=f"stairs_rise{rise:.2f}_run{run:.1f}", tile=tile, vx=vx, seconds=seconds,
                    goal_x=last_edge + min(0.15, run / 2), goal_seconds=10.0)


FLIGHT_NAME = re.compile(r"stairs_rise([\d.]+)_run([\d.]+)")            # the names linear_stairs gives


def flight_of(name: str) -> tuple[float, float] | None:
    """(rise, run) [m] of a scenario named by :func:`linear_stairs`; None for any other name, including the ones
    derived from a flight (``est_rise0.10``, ``stairs_rise0.10_run0.3_white_noise``)."""
    m = FLIGHT_NAME.fullmatch(name)
    return (float(m[1]), float(m[2])) if m else None


def stairs_easy() -> Scenario:
    """Continuous stairs, 10 cm steps (paper ablation table: Stairs-easy), 20 s."""
    return _continuous("stairs_easy", 0.10)


def stairs_hard() -> Scenario:
    """Continuous stairs, 20 cm steps (Stairs-hard), 20 s."""
    return _continuous("stairs_hard", 0.20)


def _continuous(name: str, rise: float) -> Scenario:
    """23 steps (6.9 m of flight) on a 30 m tile; success = on the last stair within the 20 s."""
    tile = TileParams(kind="linear_stairs", step_rise=rise, step_run=0.3, num_steps=23, start_offset=1.0)
    return Scenario(name=name, tile=tile, vx=0.6, seconds=20.0, goal_x=tile.start_offset + 22 * 0.3 + 0.15,
                    goal_seconds=20.0, tile_size=30.0)


def discrete() -> Scenario:
    """Discrete obstacles 5-25 cm (Discrete), 20 s; success = not falling."""
    tile = TileParams(kind="discrete", obstacle_height_min=0.05, obstacle_height_max=0.25, platform_size=1.0,
                      obstacle_count=105)   # 30 per 16 m square (the density of the earlier 16 m tile) on 30 m
    return Scenario(name="discrete", tile=tile, vx=0.6, seconds=20.0, tile_size=30.0)


def flat() -> Scenario:
    """Flat ground, vx spread over [0.3, 1.0] m/s, 20 s: falls and tracking error (training issue protocol)."""
    return Scenario(name="flat", tile=TileParams(kind="flat"), vx=0.3, vx_max=1.0, seconds=20.0,
                    tile_size=48.0)


def rough() -> Scenario:
    """Rough ground (+-4 cm, the training grid at d = 0.3), vx over [0.3, 1.0] m/s, 20 s."""
    return Scenario(name="rough", tile=TileParams(kind="rough", rough_height=0.04), vx=0.3, vx_max=1.0, seconds=20.0,
                    tile_size=48.0)


def stair_sweep(runs: tuple[float, ...] = (0.3, 0.6), rises: tuple[float, ...] = (0.05, 0.10, 0.15, 0.20, 0.25, 0.30)
                ) -> list[Scenario]:
    """The success-rate-against-rise sweep of the paper's figure."""
    return [linear_stairs(r, run) for run in runs for r in rises]


def ablation_table() -> list[Scenario]:
    return [stairs_easy(), stairs_hard(), discrete()]


def failure_set(base: Scenario) -> list[Scenario]:
    """Exteroception failures on one scenario (paper: locomotion under exteroception failure)."""
    from dataclasses import replace

    return [base] + [replace(base, name=f"{base.name}_{m}", failure=m)
                     for m in ("white_noise", "missing", "frozen", "calibration")]
