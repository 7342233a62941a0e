"""The paper's figures from finished rollouts.

Inputs are recorder data (``TrajectoryRecorder.data``, tensors (T, R, ...)); seed column 0 is
plotted. Every function writes one PNG and returns its path.
"""

from __future__ import annotations

from pathlib import Path

import torch

from neurosmc.plots.arm import arm_polylines, lost_sample
from neurosmc.plots.style import DESIRED_DASHES, JOINT_COLORS, legend_below, plt, save


def figure_desired_trajectory(robot, q0: torch.Tensor, position_d: torch.Tensor, path: Path) -> Path:
    """Fig. 4: the desired circle and the arm at its initial configuration, in 3D."""
    fig = plt.figure(figsize=(5.5, 5))
    ax = fig.add_subplot(projection="3d")
    xd = position_d.cpu()
    ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], color="k", ls=DESIRED_DASHES, lw=1.0, label="desired $x_d$ (eq. 40)")
    pts = arm_polylines(robot, q0)[0]
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="k", lw=3, label="arm at $q_0$")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("Fig. 4: desired trajectory")
    ax.legend(loc="upper left")
    return save(fig, path)


def lost_time(data: dict[str, torch.Tensor], column: int = 0) -> float | None:
    """The recorded time at which seed column ``column`` was first marked diverged, or None where
    it never was (:func:`~neurosmc.plots.arm.lost_sample`)."""
    k = lost_sample(data, column)
    return None if k is None else float(data["time"][k])


def _until(values: torch.Tensor, time: torch.Tensor, lost_at: float | None):
    """``values`` (T, ...) as float64 NumPy, NaN from ``lost_at`` on (a lost seed is frozen, and its
    flat lines would read as data)."""
    out = values.double().clone()
    if lost_at is not None:
        out[time >= lost_at] = float("nan")
    return out.numpy()


def figure_tracking(data: dict[str, torch.Tensor], title: str, path: Path) -> Path:
    """Figs. 5–6: (a) Cartesian tracking in 3D, (b) joint angles against desired, (c) joint errors.
    Where the seed was lost its lines stop there, a red line marks the time and the title says so."""
    t = data["time"].numpy()
    lost_at = lost_time(data)
    q, q_d = _until(data["q"][:, 0], data["time"], lost_at), data["q_d"].numpy()
    e = _until(data["e"][:, 0], data["time"], lost_at)
    fig = plt.figure(figsize=(17, 5.2))
    fig.subplots_adjust(wspace=0.3, bottom=0.24)
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    x = _until(data["position"][:, 0], data["time"], lost_at)
    ax.plot(x[:, 0], x[:, 1], x[:, 2], "-", color=JOINT_COLORS[0], lw=2.2, alpha=0.7, label="actual")
    if "position_d" in data:  # on top of the actual path, which covers it where tracking is good
        xd = data["position_d"].numpy()
        ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], color="k", ls=DESIRED_DASHES, lw=1.0, label="desired")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("(a) Cartesian space")
    legend_below(ax, columns=2)
    ax = fig.add_subplot(1, 3, 2)
    for j in range(q.shape[1]):
        ax.plot(t, q[:, j], "-", color=JOINT_COLORS[j % len(JOINT_COLORS)], lw=2.2, alpha=0.7, label=f"$q_{j + 1}$")
    for j in range(q.shape[1]):
        ax.plot(t, q_d[:, j], color="k", ls=DESIRED_DASHES, lw=1.0, label="desired" if j == 0 else None)
    _mark_lost(ax, lost_at)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (rad)")
    ax.set_title("(b) joint angles and desired (dashed)")
    legend_below(ax, columns=q.shape[1] + 1)
    ax = fig.add_subplot(1, 3, 3)
    for j in range(e.shape[1]):
        ax.plot(t, e[:, j], color=JOINT_COLORS[j % len(JOINT_COLORS)], lw=1, label=f"$e_{j + 1}$")
    _mark_lost(ax, lost_at)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (rad)")
    ax.set_title("(c) joint errors")
    legend_below(ax, columns=e.shape[1])
    fig.suptitle(title if lost_at is None else f"{title}: seed lost (diverged) at t = {lost_at:.3g} s",
                 color="black" if lost_at is None else "tab:red")
    return save(fig, path)


def _mark_lost(ax, lost_at: float | None) -> None:
    if lost_at is not None:
        ax.axvline(lost_at, color="tab:red", ls=":", lw=1.2, label="seed lost")


def figure_compensation(data: dict[str, torch.Tensor], path: Path) -> Path:
    """Fig. 7: the network's compensating signals q_n per joint (up to the time the seed was lost,
    marked, where it was)."""
    t = data["time"].numpy()
    lost_at = lost_time(data)
    qn = _until(data["q_n"][:, 0], data["time"], lost_at)
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for j in range(qn.shape[1]):
        ax.plot(t, qn[:, j], color=JOINT_COLORS[j % len(JOINT_COLORS)], lw=1, label=f"$q_{{n,{j + 1}}}$")
    _mark_lost(ax, lost_at)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("$q_n$ (rad)")
    lost = "" if lost_at is None else f" (seed lost at t = {lost_at:.3g} s)"
    ax.set_title("Fig. 7: NN compensating signals" + lost)
    fig.subplots_adjust(bottom=0.26)
    legend_below(ax, columns=qn.shape[1])
    return save(fig, path)
