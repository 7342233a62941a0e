"""The paper's figures from finished rollouts. The only place matplotlib is imported.

Inputs are recorder data (``TrajectoryRecorder.data``, tensors (T, R, ...)); seed column 0 is
plotted. Every function writes one PNG and returns its path.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402

from neurosmc.files import replacing  # noqa: E402

JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with replacing(path) as tmp:  # never a half-written figure
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def arm_points(robot, q: torch.Tensor) -> torch.Tensor:
    """(n + 2, 3) polyline of the arm at q: base, joint origins, end effector. q: (n,)."""
    from neurosmc.robot import dynamics

    kin = dynamics.kinematics(robot.model, q[None].to(dtype=robot.dtype, device=robot.device))
    base = torch.zeros(1, 3, dtype=kin.origin.dtype, device=kin.origin.device)
    return torch.cat([base, kin.origin[0], kin.end_effector]).cpu()


def figure_desired_trajectory(robot, q0: torch.Tensor, position_d: torch.Tensor, path: Path) -> Path:
    """Fig. 4: the desired circle and the arm at its initial configuration, in 3D."""
    fig = plt.figure(figsize=(5.5, 5))
    ax = fig.add_subplot(projection="3d")
    xd = position_d.cpu()
    ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], "r--", label="desired $x_d$ (eq. 40)")
    pts = arm_points(robot, q0)
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="k", lw=3, label="arm at $q_0$")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("Fig. 4: desired trajectory")
    ax.legend(loc="upper left")
    return _save(fig, path)


def figure_tracking(data: dict[str, torch.Tensor], title: str, path: Path) -> Path:
    """Figs. 5–6: (a) Cartesian tracking in 3D, (b) joint angles against desired, (c) joint errors."""
    t = data["time"].numpy()
    q, q_d, e = data["q"][:, 0].numpy(), data["q_d"].numpy(), data["e"][:, 0].numpy()
    fig = plt.figure(figsize=(17, 4.6))
    fig.subplots_adjust(wspace=0.3)
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    x = data["position"][:, 0].numpy()
    if "position_d" in data:
        xd = data["position_d"].numpy()
        ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], "r--", label="desired")
    ax.plot(x[:, 0], x[:, 1], x[:, 2], "b-", lw=1, label="actual")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("(a) Cartesian space")
    ax.legend(loc="upper left")
    ax = fig.add_subplot(1, 3, 2)
    for j in range(q.shape[1]):
        c = JOINT_COLORS[j % len(JOINT_COLORS)]
        ax.plot(t, q_d[:, j], "--", color=c, lw=1)
        ax.plot(t, q[:, j], "-", color=c, lw=1, label=f"$q_{j + 1}$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (rad)")
    ax.set_title("(b) joint angles (dashed: desired)")
    ax.legend(loc="upper right")  # an explicit place: "best" searches every point of every line
    ax = fig.add_subplot(1, 3, 3)
    for j in range(e.shape[1]):
        ax.plot(t, e[:, j], color=JOINT_COLORS[j % len(JOINT_COLORS)], lw=1, label=f"$e_{j + 1}$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (rad)")
    ax.set_title("(c) joint errors")
    ax.legend(loc="upper right")  # an explicit place: "best" searches every point of every line
    fig.suptitle(title)
    return _save(fig, path)


def figure_compensation(data: dict[str, torch.Tensor], path: Path) -> Path:
    """Fig. 7: the network's compensating signals q_n per joint."""
    t = data["time"].numpy()
    qn = data["q_n"][:, 0].numpy()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for j in range(qn.shape[1]):
        ax.plot(t, qn[:, j], color=JOINT_COLORS[j % len(JOINT_COLORS)], lw=1, label=f"$q_{{n,{j + 1}}}$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("$q_n$ (rad)")
    ax.set_title("Fig. 7: NN compensating signals")
    ax.legend(loc="upper right")  # an explicit place: "best" searches every point of every line
    return _save(fig, path)
