"""Exteroceptive sensor ray patterns and the privileged height-scan grid (DreamWaQ++ Sec. Privileged States)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

SENSOR_KINDS = ("depth_camera", "spinning_lidar", "livox")
RAYCASTERS = ("heightmap", "mujoco")


@dataclass(frozen=True, kw_only=True)
class SensorCfg:
    """A point-cloud sensor: its ray pattern in the sensor frame (x = optical axis, y left, z up) and its rate.

    The default is the paper's RealSense D435 (87 x 58 deg field of view, mounted 45 deg down; docs/reference.md,
    "Exteroceptive sensors"), ray-cast at 10 Hz. P = rows * cols points per scan (chosen by
    ``benchmarks/inference.py``; docs/deviations.md, "Exteroception size, chosen by measurement").
    """

    kind: str = "depth_camera"
    rows: int = 4                      # vertical rays (depth camera) / laser channels (LiDAR)
    cols: int = 4                      # horizontal rays / azimuth steps (P = 16: benchmarks/inference.py sweep)
    hfov_deg: float = 87.0             # depth camera horizontal field of view [deg]
    vfov_deg: float = 58.0             # vertical field of view [deg]; LiDARs: total vertical span
    max_range: float = 3.0             # rays longer than this are misses [m]
    period_steps: int = 5              # control steps between scans (50 Hz / 10 Hz)
    raycast: str = "heightmap"         # "heightmap": march the exact terrain height (raycast.py); "mujoco": Batch.ray
    march_step: float = 0.05           # heightmap marching step [m]


    def __post_init__(self) -> None:
        if self.kind not in SENSOR_KINDS:
            raise ValueError(f"kind must be one of {SENSOR_KINDS}, got {self.kind!r}")
        if self.rows < 1 or self.cols < 1:
            raise ValueError(f"rows and cols must be >= 1, got rows={self.rows}, cols={self.cols}")
        if not (0.0 < self.hfov_deg < 180.0) or not (0.0 < self.vfov_deg < 180.0):
            raise ValueError(f"hfov_deg and vfov_deg must be in (0, 180), got {self.hfov_deg}, {self.vfov_deg}")
        if not (0.1 <= self.max_range <= 100.0):
            raise ValueError(f"max_range must be in [0.1, 100] m, got {self.max_range}")
        if self.raycast not in RAYCASTERS:
            raise ValueError(f"raycast must be one of {RAYCASTERS}, got {self.raycast!r}")
        if not (0.005 <= self.march_step <= 0.2):
            raise ValueError(f"march_step must be in [0.005, 0.2] m, got {self.march_step}")
        if self.period_steps < 1:
            raise ValueError(f"period_steps must be >= 1, got {self.period_steps}")

    @property
    def num_points(self) -> int:
        return self.rows * self.cols


def depth_camera_rays(rows: int, cols: int, hfov_deg: float, vfov_deg: float) -> Tensor:
    """Unit ray directions of a pinhole depth camera sampled on a rows x cols pixel grid. Returns [P, 3]."""
    tu = math.tan(math.radians(hfov_deg) / 2)
    tv = math.tan(math.radians(vfov_deg) / 2)
    u = torch.linspace(-tu, tu, cols) if cols > 1 else torch.zeros(1)
    v = torch.linspace(tv, -tv, rows) if rows > 1 else torch.zeros(1)
    vv, uu = torch.meshgrid(v, u, indexing="ij")                      # [rows, cols]
    d = torch.stack((torch.ones_like(uu), -uu, vv), dim=-1).reshape(-1, 3)   # image right = -y
    return d / d.norm(dim=-1, keepdim=True)


def spinning_lidar_rays(channels: int, azimuths: int, vfov_deg: float) -> Tensor:
    """A 360 deg spinning LiDAR (Ouster OS-1 like): channels evenly spread over +-vfov/2. Returns [P, 3]."""
    el = torch.deg2rad(torch.linspace(-vfov_deg / 2, vfov_deg / 2, channels))
    az = torch.arange(azimuths) * (2 * math.pi / azimuths)
    ee, aa = torch.meshgrid(el, az, indexing="ij")
    return torch.stack((ee.cos() * aa.cos(), ee.cos() * aa.sin(), ee.sin()), dim=-1).reshape(-1, 3)


def livox_rays(num: int, vfov_deg: float, scan_index: Tensor) -> Tensor:
    """A non-repetitive rosette pattern (Livox Mid-360 like): the pattern turns with every scan.

    Args:
        num: points per scan P.
        vfov_deg: vertical span [deg].
        scan_index: [N] int, the scan counter of each robot; the pattern phase depends on it.

    Returns:
        [N, P, 3] unit directions.
    """
    t = torch.arange(num, dtype=torch.float32, device=scan_index.device) / num   # [P]
    phase = scan_index.to(torch.float32)[:, None] * 0.6180339887        # golden-ratio phase per scan, [N, 1]
    az = 2 * math.pi * (t[None] * 7.0 + phase)                            # [N, P]
    el = math.radians(vfov_deg / 2) * torch.sin(2 * math.pi * (t[None] * 11.0 + phase * 0.37))
    return torch.stack((el.cos() * az.cos(), el.cos() * az.sin(), el.sin()), dim=-1)


def sensor_rays(cfg: SensorCfg) -> Tensor:
    """Fixed ray pattern of a sensor in its own frame. [P, 3] (livox: the scan-0 pattern)."""
    if cfg.kind == "depth_camera":
        return depth_camera_rays(cfg.rows, cfg.cols, cfg.hfov_deg, cfg.vfov_deg)
    if cfg.kind == "spinning_lidar":
        return spinning_lidar_rays(cfg.rows, cfg.cols, cfg.vfov_deg)
    return livox_rays(cfg.num_points, cfg.vfov_deg, torch.zeros(1, dtype=torch.long))[0]


@dataclass(frozen=True, kw_only=True)
class HeightScanCfg:
    """Robot-centric height grid h_t: 17 x 11 points, 0.1 m spacing, yaw-aligned (docs/reference.md, "Height grid")."""

    length_points: int = 17            # along the heading
    width_points: int = 11
    spacing: float = 0.1               # [m]

    def __post_init__(self) -> None:
        if self.length_points < 1 or self.width_points < 1:
            raise ValueError(f"length_points and width_points must be >= 1, got {self.length_points}, "
                             f"{self.width_points}")
        if not (0.0 < self.spacing <= 1.0):
            raise ValueError(f"spacing must be in (0, 1] m, got {self.spacing}")

    @property
    def num_points(self) -> int:
        return self.length_points * self.width_points


def height_scan_offsets(cfg: HeightScanCfg) -> Tensor:
    """Grid offsets in the yaw-aligned base frame, x-major (front row last). Returns [G, 2]."""
    x = (torch.arange(cfg.length_points) - (cfg.length_points - 1) / 2) * cfg.spacing
    y = (torch.arange(cfg.width_points) - (cfg.width_points - 1) / 2) * cfg.spacing
    xx, yy = torch.meshgrid(x, y, indexing="ij")
    return torch.stack((xx, yy), dim=-1).reshape(-1, 2)
