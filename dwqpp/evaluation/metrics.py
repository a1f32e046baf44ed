"""Evaluation metrics as pure functions of per-step records [T, N] (DreamWaQ++ Tables: ablation, estimation)."""

from __future__ import annotations

import torch
from torch import Tensor


def first_true(flags: Tensor) -> Tensor:
    """Index of the first True along time of flags [T, N]; T where never. Returns [N] int64."""
    T = flags.shape[0]
    idx = torch.arange(T)[:, None].expand_as(flags)
    return torch.where(flags, idx, torch.full_like(idx, T)).amin(0)


def alive_mask(terminated: Tensor) -> Tensor:
    """[T, N] True up to and including the step a robot terminated (its record stops counting after)."""
    t_fall = first_true(terminated)                                             # [N]
    return torch.arange(terminated.shape[0])[:, None] <= t_fall[None]


def fell(terminated: Tensor) -> Tensor:
    """[N] bool, the robot terminated (fell or touched the ground with trunk / head) during the run."""
    return terminated.any(0)


def reached_goal(progress_x: Tensor, terminated: Tensor, goal_x: float, within_steps: int) -> Tensor:
    """Success: the base crossed ``goal_x`` (along +x from the spawn line) before falling and within ``within_steps``.

    progress_x [T, N], terminated [T, N] -> [N] bool.
    """
    t_goal = first_true(progress_x >= goal_x)
    t_fall = first_true(terminated)
    return (t_goal < within_steps) & (t_goal < t_fall)              # a fall in the same step does not count


def goal_time(progress_x: Tensor, terminated: Tensor, goal_x: float, dt: float) -> Tensor:
    """Seconds until the base first crossed ``goal_x`` before falling; inf where it never did. [T, N] x2 -> [N].

    Step t's record is the state after t + 1 control steps, so a crossing at index t takes (t + 1) * dt.
    """
    t_goal = first_true(progress_x >= goal_x)
    t_fall = first_true(terminated)
    ok = (t_goal < progress_x.shape[0]) & (t_goal < t_fall)
    return torch.where(ok, (t_goal + 1).float() * dt, torch.full(t_goal.shape, torch.inf))


def on_course(progress_x: Tensor, terminated: Tensor, x_from: float, x_to: float) -> Tensor:
    """[T, N] True on the alive steps with the base in [x_from, x_to) (the course, e.g. first riser to goal line)."""
    return alive_mask(terminated) & (progress_x >= x_from) & (progress_x < x_to)


def stall_share(v_x: Tensor, progress_x: Tensor, terminated: Tensor, x_from: float, x_to: float,
                threshold: float = 0.1) -> Tensor:
    """Share of the alive steps with the base in [x_from, x_to) (the course) spent below ``threshold`` m/s along x.

    Tells a robot that climbs slowly but steadily from one that stops and goes (stairs: the share of the flight
    spent standing). v_x, progress_x, terminated [T, N] -> [N]; nan for robots never on the course.
    """
    n_on = on_course(progress_x, terminated, x_from, x_to).sum(0)                      # [N]
    stalled = stalled_on_course(v_x, progress_x, terminated, x_from, x_to, threshold).sum(0)
    return torch.where(n_on > 0, stalled.float() / n_on.clamp(min=1), torch.full(n_on.shape, torch.nan))


def stalled_on_course(v_x: Tensor, progress_x: Tensor, terminated: Tensor, x_from: float, x_to: float,
                      threshold: float = 0.1) -> Tensor:
    """[T, N] True on the alive course steps (:func:`on_course`) with v_x below ``threshold`` m/s: the steps
    :func:`stall_share` counts as stalled."""
    return on_course(progress_x, terminated, x_from, x_to) & (v_x < threshold)


def stalled_at_riser(at_riser: Tensor, v_x: Tensor, progress_x: Tensor, terminated: Tensor, x_from: float,
                     x_to: float, threshold: float = 0.1) -> tuple[Tensor, Tensor]:
    """How each robot stands when it stalls on the course (:func:`stall_share`'s steps): the share of its stalled
    steps with any foot at a riser (dwqpp.envs.rewards.feet_at_riser), and with each foot there.

    at_riser [T, N, F] bool, v_x, progress_x, terminated [T, N] -> ([N], [N, F]); nan for robots that never stalled
    on the course. A step with two feet at a riser counts once in the first, once per foot in the second.
    """
    stalled = stalled_on_course(v_x, progress_x, terminated, x_from, x_to, threshold)  # [T, N]
    n = stalled.sum(0).float()                                                          # [N]
    share_any = (stalled & at_riser.any(-1)).sum(0) / n.clamp(min=1)
    share_feet = (stalled[..., None] & at_riser).sum(0) / n.clamp(min=1)[:, None]       # [N, F]
    none = n == 0
    return share_any.masked_fill(none, torch.nan), share_feet.masked_fill(none[:, None], torch.nan)


def value_at_end(x: Tensor, terminated: Tensor) -> Tensor:
    """The value of a running counter x [T, N] at the fall, or at the last step. Returns [N]."""
    t = first_true(terminated).clamp(max=x.shape[0] - 1)
    return x.gather(0, t[None])[0]


def tracking_error(cmd_xy: Tensor, v_xy: Tensor, terminated: Tensor) -> Tensor:
    """Mean ||v^cmd_xy - v_xy|| over the steps alive. [T, N, 2] x2, [T, N] -> [N]."""
    m = alive_mask(terminated).float()
    return ((cmd_xy - v_xy).norm(dim=-1) * m).sum(0) / m.sum(0).clamp(min=1)


def abs_error(estimate: Tensor, truth: Tensor, terminated: Tensor) -> Tensor:
    """Mean |estimate - truth| per component over the steps alive. [T, N, C] x2 -> [N, C]."""
    m = alive_mask(terminated).float()[..., None]
    return ((estimate - truth).abs() * m).sum(0) / m.sum(0).clamp(min=1)


def mean_std(x: Tensor) -> tuple[float, float]:
    """(mean, std) over robots; std 0 for one robot."""
    x = x.float()
    return float(x.mean()), float(x.std()) if x.numel() > 1 else 0.0
