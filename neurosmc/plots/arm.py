"""Pictures of the arm itself: one configuration (``plot_configuration``)
and an animation of recorded runs following their path (``animate_arm``, a GIF)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch

from neurosmc.files import replacing
from neurosmc.plots.style import DESIRED_DASHES, JOINT_COLORS, plt, save


def arm_polylines(robot, q: torch.Tensor) -> torch.Tensor:
    """(F, n + 2, 3) on the CPU: the base, every joint origin and the end effector of the arm at
    each configuration of q: (F, n) (or (n,), giving (1, n + 2, 3))."""
    from neurosmc.robot import dynamics

    q = torch.as_tensor(q)
    q = q[None] if q.dim() == 1 else q
    if q.dim() != 2 or q.shape[1] != robot.n_joints:
        raise ValueError(f"q must be ({robot.n_joints},) or (F, {robot.n_joints}) for this arm, got {tuple(q.shape)}")
    kin = dynamics.kinematics(robot.model, q.to(dtype=robot.dtype, device=robot.device))
    base = torch.zeros(q.shape[0], 1, 3, dtype=kin.origin.dtype, device=kin.origin.device)
    return torch.cat([base, kin.origin, kin.end_effector[:, None]], dim=1).detach().cpu().double()


def _frame_axes(ax, points: torch.Tensor) -> None:
    """Equal scales on x, y, z around every point shown (points: (..., 3))."""
    flat = points.reshape(-1, 3)
    low, high = flat.min(0).values, flat.max(0).values
    centre, half = (low + high) / 2, float((high - low).max()) / 2 * 1.05 + 1e-6
    ax.set_xlim(float(centre[0]) - half, float(centre[0]) + half)
    ax.set_ylim(float(centre[1]) - half, float(centre[1]) + half)
    ax.set_zlim(float(centre[2]) - half, float(centre[2]) + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def face_on(ax, path_points: torch.Tensor) -> None:
    """Look at the 3D axes ``ax`` along the normal of the plane the path ``path_points``: (T, 3)
    lies in (its least principal direction), from the side above it, with an orthographic
    projection: a circle is drawn as a circle, not the ellipse of the default view. A path too short
    to have a plane leaves the view alone."""
    import math

    points = torch.as_tensor(path_points).detach().cpu().double().reshape(-1, 3)
    if points.shape[0] < 3:
        return
    centred = points - points.mean(0)
    singular = torch.linalg.svdvals(centred)
    if float(singular[1]) <= 1e-9 * max(float(singular[0]), 1e-300):  # a line or a point: no plane
        return
    normal = torch.linalg.svd(centred, full_matrices=False).Vh[-1]
    normal = -normal if normal[2] < 0 else normal  # seen from above
    ax.view_init(elev=math.degrees(math.asin(max(-1.0, min(1.0, float(normal[2]))))),
                 azim=math.degrees(math.atan2(float(normal[1]), float(normal[0]))))
    ax.set_proj_type("ortho")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # a pane seen edge-on would cut across the picture
        axis.pane.fill = False


def plot_configuration(robot, q: torch.Tensor, path: str | Path | None = None, desired: torch.Tensor | None = None,
                       title: str | None = None):
    """The arm at one configuration q: (n,) in 3D (links, joints, end effector), with the desired
    end-effector path (T, 3) when given, seen face-on to it (:func:`face_on`). Written to ``path``
    (PNG) and its path returned, or the matplotlib figure returned when ``path`` is None."""
    points = arm_polylines(robot, q)[0]
    fig = plt.figure(figsize=(5.5, 5))
    ax = fig.add_subplot(projection="3d")
    shown = [points]
    if desired is not None:
        xd = torch.as_tensor(desired).detach().cpu().double()
        ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], color="k", ls=DESIRED_DASHES, lw=1.0, label="desired path")
        shown.append(xd)
        face_on(ax, xd)
    ax.plot(points[:, 0], points[:, 1], points[:, 2], "-o", color=JOINT_COLORS[0], lw=3, ms=5, label="arm")
    ax.plot(points[-1:, 0], points[-1:, 1], points[-1:, 2], "o", color=JOINT_COLORS[3], ms=7, label="end effector")
    _frame_axes(ax, torch.cat([s.reshape(-1, 3) for s in shown]))
    ax.set_title(title or "q = [" + ", ".join(f"{v:.3g}" for v in torch.as_tensor(q).flatten().tolist()) + "] rad")
    ax.legend(loc="upper left", fontsize=8)
    if path is None:
        return fig
    return save(fig, Path(path))


def lost_sample(data: dict[str, torch.Tensor], column: int = 0) -> int | None:
    """The recorded row at which seed column ``column`` was first marked diverged (its ``active``
    record False), or None where it never was (or the recording has no ``active``)."""
    if "active" not in data:
        return None
    lost = ~data["active"][:, column].bool()
    return int(lost.nonzero()[0]) if bool(lost.any()) else None


def _lost_frames(data: dict[str, torch.Tensor], pick: torch.Tensor, time: torch.Tensor) -> dict[int, tuple[int, float]]:
    """{seed column: (the first frame at or after its loss, the time it was lost)} of the columns
    whose ``active`` record turns False."""
    out = {}
    for r in range(data["active"].shape[1] if "active" in data else 0):
        k = lost_sample(data, r)
        if k is not None:
            out[r] = (int((pick >= k).nonzero()[0]) if bool((pick >= k).any()) else len(pick), float(time[k]))
    return out


ANIMATION_FPS = 10  # frames per second of simulated time (the GIF plays in real time)


def animate_arm(robot, recordings: Sequence[tuple[str, dict[str, torch.Tensor]]], path: str | Path,
                fps: float = ANIMATION_FPS, max_frames: int = 200, dpi: int = 80) -> Path:
    """A GIF of recorded runs: one panel per (title, recording) (``TrajectoryRecorder.data``), the
    arm of each recorded seed column following its path, the desired path dashed, the end
    effector's trail drawn, seen face-on to the desired path (:func:`face_on`: the circle a circle); a
    seed column that was lost (its ``active`` record False) is drawn grey from then on and its panel
    says when. ``fps`` frames per simulated second (at most ``max_frames`` frames),
    played in real time. The axes and the desired path are drawn once and each frame draws only
    the arms over them (a full 3D redraw per frame costs tens of times more). Written whole or not
    at all; returns its path."""
    import numpy as np
    from PIL import Image

    if not recordings:
        raise ValueError("animate_arm needs at least one recording")
    time = recordings[0][1]["time"].double()
    duration = float(time[-1] - time[0]) if time.numel() > 1 else 0.0
    frames = max(2, min(max_frames, int(duration * fps) + 1))
    pick = torch.searchsorted(time.contiguous(), torch.linspace(float(time[0]), float(time[-1]), frames,
                                                                dtype=torch.float64)).clamp_max(time.numel() - 1)
    fig = plt.figure(figsize=(5.2 * len(recordings), 5.2), dpi=dpi)
    panels = []
    for i, (title, data) in enumerate(recordings):
        ax = fig.add_subplot(1, len(recordings), i + 1, projection="3d")
        q = data["q"][pick].double()  # (F, R, n)
        lines = arm_polylines(robot, q.reshape(-1, q.shape[-1])).reshape(frames, q.shape[1], -1, 3)
        shown = [lines]
        if "position_d" in data:
            xd = data["position_d"].double()
            ax.plot(xd[:, 0], xd[:, 1], xd[:, 2], color="k", ls=DESIRED_DASHES, lw=1.0, label="desired")
            shown.append(xd)
            face_on(ax, xd)
        _frame_axes(ax, torch.cat([s.reshape(-1, 3) for s in shown]))
        lost = _lost_frames(data, pick, time)
        ax.set_title(title + "".join(f"\nseed column {r} lost at t = {at:.3g} s" for r, (_, at) in lost.items()),
                     fontsize=10, color="black" if not lost else "tab:red")
        trails = [ax.plot([], [], [], "-", color=JOINT_COLORS[(r + 3) % len(JOINT_COLORS)], lw=1.6, animated=True,
                          label="end effector" if r == 0 else None)[0] for r in range(q.shape[1])]
        arms = [ax.plot([], [], [], "-o", color=JOINT_COLORS[r % len(JOINT_COLORS)], lw=2.5, ms=4, animated=True)[0]
                for r in range(q.shape[1])]
        ax.legend(loc="upper left", fontsize=8)
        panels.append((ax, lines, arms, trails, lost))
    clock = fig.text(0.5, 0.03, "", ha="center", animated=True)
    canvas = fig.canvas
    try:
        canvas.draw()  # the axes and the desired paths, once
        background = canvas.copy_from_bbox(fig.bbox)
        images = []
        for f in range(frames):
            canvas.restore_region(background)
            for ax, lines, arms, trails, lost in panels:
                for r, (arm, trail) in enumerate(zip(arms, trails, strict=True)):
                    pts, tip = lines[f, r], lines[: f + 1, r, -1]
                    if r in lost and f >= lost[r][0]:
                        arm.set_color("0.6")
                    trail.set_data_3d(tip[:, 0], tip[:, 1], tip[:, 2])
                    arm.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
                    ax.draw_artist(trail)
                    ax.draw_artist(arm)
            clock.set_text(f"t = {float(time[pick[f]]):.2f} s")
            fig.draw_artist(clock)
            frame = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
            if not images:  # the palette of the first frame (the same colours throughout), found once
                palette = frame.quantize(colors=64, method=Image.Quantize.FASTOCTREE)
            images.append(frame.quantize(palette=palette, dither=Image.Dither.NONE))
    finally:
        plt.close(fig)
    frame_ms = max(20, round(1000 * duration / (frames - 1))) if duration else round(1000 / fps)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        images[0].save(tmp, save_all=True, append_images=images[1:], duration=frame_ms, loop=0)
    return path
