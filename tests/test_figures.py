"""Figures a person reads at a glance: units on the axes, tick labels that do not overlap, legends
that stay in their panel, a lost seed marked as lost, and the arm seen face-on to its circle."""

from __future__ import annotations

import math

import pytest
import torch

from neurosmc.metrics.units import display, option_label


def _keep(monkeypatch, module) -> list:
    """The figures ``module`` saves, kept open instead of written."""
    figures = []
    monkeypatch.setattr(module, "save", lambda fig, path: figures.append(fig) or path)
    return figures


def _overlapping(boxes) -> bool:
    boxes = [b for b in boxes if b.width > 0]
    return any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_a_metric_is_shown_in_its_unit_and_an_option_with_its_own():
    assert display("rms_cartesian_error") == ("Cartesian RMS error (mm)", 1e3)  # stored in m
    assert display("rms_joint_error") == ("joint RMS error (rad)", 1.0)
    assert display("band_number") == ("band number Ks·dt / (φ·min M_ii) (dimensionless)", 1.0)
    assert display("some_new_metric") == ("some_new_metric", 1.0)  # not known: no unit claimed
    assert option_label("controller.Ks") == "controller.Ks (N·m)"
    assert option_label("sim.dt") == "sim.dt (s)"
    assert option_label("perturbation.payload_mass_max") == "perturbation.payload_mass_max (kg)"
    assert option_label("learning.momentum") == "learning.momentum (dimensionless)"
    assert option_label("learning.gamma") == "learning.gamma"


def test_the_paired_figure_ticks_do_not_overlap_and_lost_seeds_sit_on_the_edge(monkeypatch, tmp_path):
    """An axis spanning under a decade (SMC's 6.3 mm beside neuro-SMC's 2 mm) is ticked in plain
    numbers that do not overlap; a seed one controller lost is on that controller's edge, counted
    in the title."""
    from neurosmc.plots import paired as paired_plots

    figures = _keep(monkeypatch, paired_plots)
    smc = [6.3e-3] * 20 + [None, 6.3e-3, None]
    nsmc = [2e-3 + 1e-5 * i for i in range(20)] + [2.1e-3, None, None]
    paired_plots.figure_paired(smc, nsmc, tmp_path / "paired.png")
    (ax,) = figures[0].axes
    figures[0].canvas.draw()
    renderer = figures[0].canvas.get_renderer()
    for axis in (ax.xaxis, ax.yaxis):
        labels = [t for t in axis.get_ticklabels(which="both") if t.get_text() and t.get_visible()]
        low, high = axis.get_view_interval()
        shown = [t for t in labels if low <= t.get_position()[axis is ax.yaxis] <= high]
        assert len(shown) >= 2, [t.get_text() for t in labels]
        assert not _overlapping([t.get_window_extent(renderer) for t in shown]), [t.get_text() for t in shown]
        assert all("10^" not in t.get_text() and "times" not in t.get_text() for t in shown)
    assert ax.get_xlabel() == "SMC: Cartesian RMS error (mm)"
    assert ax.get_title() == "20 seeds, paired, 1 lost by SMC, 1 lost by neuro-SMC, 1 by both"
    lost = {c.get_label(): c.get_offsets() for c in ax.collections if c.get_label().startswith("lost")}
    high = ax.get_xlim()[1]
    assert lost["lost by SMC"].tolist() == [pytest.approx([high, 2.1])]  # SMC's value would be off the axis
    assert lost["lost by neuro-SMC"].tolist() == [pytest.approx([6.3, high])]


def _recording(steps: int, joints: int, lost_at: int | None = None, columns: int = 1) -> dict:
    t = torch.linspace(0, 2, steps, dtype=torch.float64)
    angle = 2 * math.pi * t / 2
    q_d = torch.stack([torch.sin(t + j) for j in range(joints)], 1)
    q = q_d[:, None].repeat(1, columns, 1) + 1e-3
    active = torch.ones(steps, columns, dtype=torch.bool)
    if lost_at is not None:
        active[lost_at:, 0] = False
        q[lost_at:, 0] = q[lost_at - 1, 0]  # frozen, as the loop freezes a diverged seed
    position_d = torch.stack([0.4 + 0.1 * torch.cos(angle), 0.1 * torch.sin(angle), 0.5 + 0.05 * torch.sin(angle)], 1)
    return {"time": t, "q": q, "q_d": q_d, "e": q_d[:, None] - q, "position": position_d[:, None].repeat(1, columns, 1),
            "position_d": position_d, "q_n": torch.zeros(steps, columns, joints, dtype=torch.float64), "active": active}


def test_a_seven_joint_tracking_figure_keeps_each_legend_inside_its_panel(monkeypatch, tmp_path):
    from neurosmc.plots import paper_figures

    figures = _keep(monkeypatch, paper_figures)
    paper_figures.figure_tracking(_recording(50, 7), "Panda", tmp_path / "t.png")
    fig = figures[0]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend().get_window_extent(renderer) for ax in fig.axes]
    assert not _overlapping(legends)
    for ax, legend in zip(fig.axes[1:], legends[1:], strict=True):  # the 2D panels: within their width
        panel = ax.get_window_extent(renderer)
        assert legend.x0 >= panel.x0 - 20 and legend.x1 <= panel.x1 + 20, ax.get_title()


def test_a_lost_seed_is_marked_where_it_was_lost_and_its_frozen_lines_stop(monkeypatch, tmp_path):
    from neurosmc.plots import paper_figures

    figures = _keep(monkeypatch, paper_figures)
    data = _recording(50, 3, lost_at=30)
    lost = float(data["time"][30])
    assert paper_figures.lost_time(data) == pytest.approx(lost)
    assert paper_figures.lost_time(_recording(50, 3)) is None
    paper_figures.figure_tracking(data, "Fig. 6", tmp_path / "t.png")
    fig = figures[0]
    assert f"seed lost (diverged) at t = {lost:.3g} s" in fig._suptitle.get_text()
    for ax in fig.axes[1:]:
        marks = [line for line in ax.get_lines() if line.get_label() == "seed lost"]
        assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(lost)
    errors = [line for line in fig.axes[2].get_lines() if line.get_label().startswith("$e")]
    y = torch.as_tensor(errors[0].get_ydata())
    assert torch.isfinite(y[:30]).all() and torch.isnan(y[30:]).all()  # not the flat line of a frozen seed
    paper_figures.figure_compensation(data, tmp_path / "c.png")
    assert "seed lost at t" in figures[1].axes[0].get_title()


def test_the_arm_is_seen_face_on_to_its_slanted_circle(paper_arm):
    """plot_configuration with a slanted circle: projected to the screen, the circle's extent is the
    same across as up (a circle, not the ellipse of the default view)."""
    from mpl_toolkits.mplot3d import proj3d

    from neurosmc.plots import plot_configuration
    from neurosmc.plots.style import plt

    angle = torch.linspace(0, 2 * math.pi, 200, dtype=torch.float64)
    tilt = 0.6
    u, v = torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, math.cos(tilt), math.sin(tilt)])
    circle = torch.tensor([0.3, 0.2, 0.6]) + 0.1 * (torch.cos(angle)[:, None] * u + torch.sin(angle)[:, None] * v)
    fig = plot_configuration(paper_arm, torch.tensor([0.3, 0.8, -1.1], dtype=torch.float64), desired=circle)
    ax = fig.axes[0]
    fig.canvas.draw()
    x, y, _ = proj3d.proj_transform(circle[:, 0].numpy(), circle[:, 1].numpy(), circle[:, 2].numpy(), ax.get_proj())
    points = ax.transData.transform(list(zip(x, y, strict=True)))
    width, height = points[:, 0].max() - points[:, 0].min(), points[:, 1].max() - points[:, 1].min()
    assert width == pytest.approx(height, rel=0.02)
    assert ax._focal_length == math.inf  # orthographic: no perspective squeezes it
    plt.close(fig)


def test_the_animation_says_when_a_seed_was_lost(monkeypatch, tmp_path, paper_arm):
    from neurosmc.plots import animate_arm
    from neurosmc.plots import arm as arm_plots

    titles = []
    real = arm_plots.plt.close
    monkeypatch.setattr(arm_plots.plt, "close", lambda fig: titles.extend(a.get_title() for a in fig.axes) or real(fig))
    data = _recording(40, 3, lost_at=20, columns=2)
    data["q"] = torch.zeros_like(data["q"]) + torch.tensor([0.3, 0.8, -1.1], dtype=torch.float64)
    animate_arm(paper_arm, [("neuro-SMC", data)], tmp_path / "arm.gif", fps=10)
    assert titles == [f"neuro-SMC\nseed column 0 lost at t = {float(data['time'][20]):.3g} s"]


def test_a_paired_summary_axis_over_many_decades_keeps_its_labels_apart(monkeypatch, tmp_path):
    """A ratio of 9e4 beside 0.6 (a reading whose network diverges): at most seven powers of ten,
    written short (1e4), none overlapping."""
    from neurosmc.plots import paired as paired_plots

    figures = _keep(monkeypatch, paired_plots)
    names = ("cartesian", "joint_1")
    header = ["job", "variant"] + [f"{n}_{s}" for n in names for s in ("ratio", "ratio_low", "ratio_high")]
    table = [["0", "a", 0.3, 0.29, 0.31, 0.6, 0.5, 0.7], ["1", "b", 146.0, None, None, 9e4, None, None]]
    paired_plots.figure_paired_sweep(header, table, tmp_path / "p.png")
    fig = figures[0]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        low, high = ax.get_xlim()
        shown = [t for t in ax.get_xticklabels() if t.get_text() and low <= t.get_position()[0] <= high]
        assert 2 <= len(shown) <= 9
        assert not _overlapping([t.get_window_extent(renderer) for t in shown]), [t.get_text() for t in shown]
    assert "1e4" in [t.get_text() for t in fig.axes[1].get_xticklabels()]


def test_a_tradeoffs_point_labels_do_not_overlap_in_a_cluster(monkeypatch, tmp_path):
    """Ten runs within a few per cent of each other (the baselines' cluster): every label drawn,
    none over another."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _keep(monkeypatch, sweep_plots)
    rows = [{"job": str(i), "status": "ok", "overrides": {"variant": f"baselines/controller_{i}"},
             "metrics": {"rms_cartesian_error": {"mean": 6e-3 * (1 + 0.01 * i)},
                         "chattering": {"mean": [2.0 * (1 + 0.01 * (i % 3))] * 3}}} for i in range(10)]
    sweep_plots.figure_tradeoff(rows, tmp_path / "tradeoff.png")
    (ax,) = figures[0].axes
    figures[0].canvas.draw()
    renderer = figures[0].canvas.get_renderer()
    texts = [t for t in ax.texts if t.get_text()]
    assert sorted(t.get_text() for t in texts) == sorted(f"variant=baselines/controller_{i}" for i in range(10))
    assert not _overlapping([t.get_window_extent(renderer) for t in texts]), [t.get_text() for t in texts]


def test_a_three_key_tradeoff_has_a_panel_per_plant_a_colour_per_controller_and_labels_apart(monkeypatch, tmp_path):
    """The stability map's 60 runs (controller x plant x Ks): a panel per plant, a legend entry
    per controller, each point labelled with its Ks alone, no two labels of a panel overlapping."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _keep(monkeypatch, sweep_plots)
    rows = [{"job": f"{c}{p}{k}", "status": "ok",
             "overrides": {"controller": controller, "plant": plant, "controller.Ks": str(ks)},
             "metrics": {"rms_cartesian_error": {"mean": 1e-3 * (1 + c) * (1 + 0.1 * k)},
                         "chattering": {"mean": [ks * (1 + 0.05 * c)] * 3}}}
            for c, controller in enumerate(["smc", "nsmc", "torque_nn", "model_smc"])
            for p, plant in enumerate(["nominal", "model_error", "varied"])
            for k, ks in enumerate([2, 5, 10, 20, 50])]
    sweep_plots.figure_tradeoff(rows, tmp_path / "tradeoff.png")
    fig = figures[0]
    assert [ax.get_title() for ax in fig.axes] == ["plant=nominal", "plant=model_error", "plant=varied"]
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["smc", "nsmc", "torque_nn", "model_smc"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        texts = [t for t in ax.texts if t.get_text()]
        assert sorted(t.get_text() for t in texts) == sorted(["2", "5", "10", "20", "50"] * 4)
        assert not _overlapping([t.get_window_extent(renderer) for t in texts]), [t.get_text() for t in texts]


def test_a_tradeoff_of_long_labels_numbers_its_points_and_keys_them_below(monkeypatch, tmp_path):
    """The model-error mix's 16 runs of four keys: each point a number, the key (number, colour,
    the run's values) under the axes, the numbers apart."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _keep(monkeypatch, sweep_plots)
    rows = [{"job": str(i), "status": "ok",
             "overrides": {"controller": c, "perturbation.mass_scale_std": m, "perturbation.payload_mass_max": p},
             "metrics": {"rms_cartesian_error": {"mean": (6e-3 if c == "smc" else 2e-3) * (1 + 0.01 * i)},
                         "chattering": {"mean": [150.0 + i / 4] * 3}}}
            for i, (c, m, p) in enumerate((c, m, p) for c in ("smc", "nsmc") for m in ("0.0", "0.1")
                                          for p in ("0.0", "0.5"))]
    sweep_plots.figure_tradeoff(rows, tmp_path / "tradeoff.png")
    (ax,) = figures[0].axes
    figures[0].canvas.draw()
    renderer = figures[0].canvas.get_renderer()
    texts = [t for t in ax.texts if t.get_text()]
    assert sorted(int(t.get_text()) for t in texts) == list(range(1, 9))
    assert not _overlapping([t.get_window_extent(renderer) for t in texts])
    key = [t.get_text() for t in ax.get_legend().get_texts()]
    assert key[0] == "1: controller=smc, mass_scale_std=0.0, payload_mass_max=0.0" and len(key) == 8
