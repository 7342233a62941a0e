"""Lost seeds are never silent: the counts and times beside every error, the warning line, the sweep
summary's status; and the figures show what they are for (log axes where errors span decades, the
desired path visible, legends off the curves, the arm where the kinematics put it)."""

from __future__ import annotations

import math

import matplotlib
import pytest
import torch

from neurosmc.metrics import TrackingMetrics
from neurosmc.metrics.sweep import collect_jobs, objective, summary_table
from neurosmc.metrics.track import track_status, track_summary, track_warning
from neurosmc.plots import plot_configuration
from neurosmc.simulation import Sample

matplotlib.use("Agg")


def _sample(k: int, error: torch.Tensor, active: torch.Tensor, dt: float = 0.1) -> Sample:
    """Sample k with joint errors ``error`` (B, n): q = −e about q_d = 0."""
    from neurosmc.control.sliding_mode import ControlOutput

    batch, n = error.shape
    zeros = torch.zeros(batch, n, dtype=torch.float64)
    control = ControlOutput(tau=zeros, feedback=zeros, switching=zeros, surface=zeros)
    return Sample(index=k, time=k * dt, q=-error, qd=zeros, q_d=zeros[0], qd_d=zeros[0], e=error, ed=zeros,
                  control=control, q_n=None, position=torch.zeros(batch, 3, dtype=torch.float64), position_d=None,
                  active=active, update_norm=None)


def test_the_metrics_say_when_each_seed_left_the_track():
    """Seed 0 stays within 0.05 rad, seed 1 leaves it at t = 1.2 s (after the 1 s settle time; its
    larger error before then does not count), seed 2 diverges at t = 0.5 s."""
    metrics = TrackingMetrics(settle_time=1.0, on_track_threshold=0.05, stability=False)
    metrics.start(30, 3, 2)
    active = torch.ones(3, dtype=torch.bool)
    for k in range(30):
        t = k * 0.1
        error = torch.tensor([[0.01, -0.02], [0.3 if t < 0.9 else (0.06 if t > 1.15 else 0.0), 0.0], [0.0, 0.0]],
                             dtype=torch.float64)
        if k == 5:
            active = torch.tensor([True, True, False])
        metrics.on_sample(_sample(k, error, active))
    left = metrics.left_track_time()
    assert left[0].isnan() and left[1].item() == pytest.approx(1.2) and left[2].isnan()
    diverged = torch.tensor([False, False, True])
    track = track_summary(diverged, torch.tensor([0.0, 0.0, 0.5]), metrics.per_seed()["on_track"], left)
    assert track == {"num_seeds": 3, "diverged": 1, "diverged_fraction": 1 / 3, "first_divergence_s": 0.5,
                     "off_track": 1, "on_track_fraction": 1 / 3, "first_off_track_s": pytest.approx(1.2)}
    line = track_warning(track, "neuro-SMC")
    assert line == ("warning: neuro-SMC: 1 of 3 seeds diverged (the first at t = 0.5 s) and 1 more of 3 went off "
                    "track (the first at t = 1.2 s); the errors are over the other 2")
    assert track_status(track) == "lost track: 2 of 3 seeds (1 diverged)"


def test_a_run_that_kept_every_seed_says_nothing_and_reads_ok():
    track = track_summary(torch.zeros(4, dtype=torch.bool), torch.zeros(4), torch.ones(4, dtype=torch.float64),
                          torch.full((4,), math.nan))
    assert track["on_track_fraction"] == 1.0 and track["off_track"] == 0 and track["first_off_track_s"] is None
    assert track_warning(track) is None and track_status(track) == "ok"
    short = track_summary(torch.zeros(2, dtype=torch.bool), torch.zeros(2), None, None)  # shorter than the settle time
    assert "on_track_fraction" not in short and track_status(short) == "ok"
    everyone = track_summary(torch.ones(2, dtype=torch.bool), torch.tensor([0.3, 0.2]), None, None)
    assert track_status(everyone) == "all seeds diverged" and everyone["first_divergence_s"] == 0.2


def _job(directory, number: int, ks: str, rms: float, track: dict):
    import json

    job = directory / str(number)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(f"- controller.Ks={ks}\n")
    metrics = {"num_seeds": track["num_seeds"], "diverged": track["diverged"], "track": track,
               "rms_cartesian_error": {"mean": rms, "ci95": rms / 10},
               "rms_joint_error": {"mean": [rms, rms, rms], "ci95": [0.0, 0.0, 0.0]}}
    (job / "metrics.json").write_text(json.dumps(metrics))


def test_the_sweep_summary_shows_the_fractions_beside_the_errors_and_does_not_call_a_lost_run_ok(tmp_path):
    lost = {"num_seeds": 10, "diverged": 0, "diverged_fraction": 0.0, "first_divergence_s": None, "off_track": 10,
            "on_track_fraction": 0.0, "first_off_track_s": 1.0}
    kept = {**lost, "off_track": 0, "on_track_fraction": 1.0, "first_off_track_s": None}
    _job(tmp_path, 0, "20", 0.83, lost)
    _job(tmp_path, 1, "100", 2e-4, kept)
    header, rows = summary_table(collect_jobs(tmp_path))
    column = {name: i for i, name in enumerate(header)}
    assert column["diverged_fraction"] < column["rms_cartesian_error_mean"]  # beside the errors, before them
    assert [row[column["on_track_fraction"]] for row in rows] == [0.0, 1.0]
    assert [row[column["status"]] for row in rows] == ["lost track: 10 of 10 seeds (0 diverged)", "ok"]
    # the on-track fraction's 95% interval is Clopper-Pearson's: beta quantiles at k and n - k + 1
    from scipy.stats import beta

    assert [row[column["on_track_low"]] for row in rows] == pytest.approx([0.0, beta.ppf(0.025, 10, 1)])
    assert [row[column["on_track_high"]] for row in rows] == pytest.approx([beta.ppf(0.975, 1, 10), 1.0])


def _captured(monkeypatch, module) -> list:
    """The figures ``module`` saves, kept open instead of written."""
    figures = []

    def keep(fig, path):
        figures.append(fig)
        return path

    monkeypatch.setattr(module, "save", keep)
    return figures


def test_a_sweep_whose_errors_span_decades_is_drawn_on_log_axes(monkeypatch, tmp_path):
    from neurosmc.plots import sweep as sweep_plots

    figures = _captured(monkeypatch, sweep_plots)
    rows = []
    for ks, smc, nsmc in (("5", 0.8, 2e-3), ("20", 0.4, 1e-3), ("100", 1e-2, 4e-4)):
        for controller, value in (("smc", smc), ("nsmc", nsmc)):
            rows.append({"job": str(len(rows)), "status": "ok",
                         "overrides": {"controller": controller, "controller.Ks": ks},
                         "metrics": {"rms_cartesian_error": {"mean": value, "ci95": value / 2}}})
    sweep_plots.figure_sweep(rows, "controller.Ks", tmp_path / "sweep.png")
    (ax,) = figures[0].axes
    assert ax.get_yscale() == "log" and ax.get_xscale() == "log"
    assert min(ax.get_ylim()) < 0.4  # the smallest error (0.4 mm) is inside the axes, not flattened at zero
    assert ax.get_ylabel() == "Cartesian RMS error (mm), mean and 95% CI" and ax.get_xlabel() == "controller.Ks (N·m)"
    rows_narrow = [dict(r, metrics={"rms_cartesian_error": {"mean": 1.0 + i, "ci95": 0.1}}) for i, r in enumerate(rows)]
    sweep_plots.figure_sweep(rows_narrow, "controller.Ks", tmp_path / "narrow.png")
    assert figures[1].axes[0].get_yscale() == "linear"


def test_the_chattering_trade_off_is_a_point_per_run_and_the_track_fraction_a_line(monkeypatch, tmp_path):
    """tradeoff: each row's Cartesian RMS error against its chattering averaged over joints, labelled
    with its swept values; a row without both is left out, and fewer than two points draw nothing.
    The sweep figure of a track fraction reads it from the run's track."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _captured(monkeypatch, sweep_plots)
    rows = [{"job": str(i), "status": "ok", "overrides": {"controller.switching": sw, "controller.boundary_layer": phi},
             "metrics": {"rms_cartesian_error": {"mean": rms, "ci95": 0.0}, "chattering": {"mean": chat, "ci95": None},
                         "track": {"on_track_fraction": on}}}
            for i, (sw, phi, rms, chat, on) in enumerate([("sign", "0.01", 2e-3, [100.0, 200.0, 300.0], 1.0),
                                                          ("tanh", "0.01", 3e-3, [10.0, 20.0, 30.0], 0.5),
                                                          ("tanh", "0.1", 9e-3, [1.0, 2.0, 3.0], 0.0)])]
    rows.append({"job": "3", "status": "failed: x", "overrides": {"controller.switching": "tanh",
                                                                   "controller.boundary_layer": "1"}, "metrics": None})
    assert sweep_plots.figure_tradeoff(rows, tmp_path / "tradeoff.png") == tmp_path / "tradeoff.png"
    (ax,) = figures[0].axes
    xs, ys = zip(*[c.get_offsets()[0] for c in ax.collections], strict=True)
    assert list(xs) == [200.0, 20.0, 2.0] and list(ys) == pytest.approx([2.0, 3.0, 9.0]) and ax.get_xscale() == "log"
    assert ax.get_xlabel().endswith("(N·m), mean over seeds and joints")  # stored in m, shown in mm
    assert ax.get_ylabel() == "Cartesian RMS error (mm), mean over seeds"
    assert [t.get_text() for t in ax.texts][1] == "switching=tanh, boundary_layer=0.01"
    assert sweep_plots.figure_tradeoff(rows[:1], tmp_path / "one.png") is None
    sweep_plots.figure_sweep(rows, "controller.boundary_layer", tmp_path / "on_track.png", "on_track_fraction")
    (line,) = [line for line in figures[1].axes[0].lines if line.get_label() == "controller.switching=tanh"]
    assert list(line.get_ydata()) == [0.5, 0.0]
    assert figures[1].axes[0].get_ylabel() == "fraction of seeds on track (dimensionless)"
    assert figures[1].axes[0].get_xlabel() == "controller.boundary_layer (rad/s)"


def test_the_size_figure_is_a_line_per_architecture_and_the_rest_of_the_sweep(monkeypatch, tmp_path):
    """network_size: each row's error at its learned parameters, a line per (network class, the
    swept overrides that do not set the network), in order of size; nothing without two sizes."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _captured(monkeypatch, sweep_plots)

    def row(variant, controller, architecture, learned, rms):
        return {"job": variant + controller, "status": "ok",
                "overrides": {"variant": variant, "controller": controller},
                "metrics": {"rms_cartesian_error": {"mean": rms, "ci95": 1e-4},
                            "network": {"architecture": architecture, "learned_parameters": learned}}}

    rows = [row("a/big", "nsmc", "RBF", 75, 1e-3), row("a/small", "nsmc", "RBF", 21, 2e-3),
            row("a/small", "torque_nn", "RBF", 21, 3e-3), row("a/mlp", "nsmc", "MLP", 211, 4e-3)]
    assert sweep_plots.figure_network_size(rows, tmp_path / "size.png") == tmp_path / "size.png"
    lines = {c.get_label(): c for c in figures[0].axes[0].containers}
    assert set(lines) == {"RBF, controller=nsmc", "RBF, controller=torque_nn", "MLP, controller=nsmc"}
    x, y = lines["RBF, controller=nsmc"].lines[0].get_data()
    assert list(x) == [21, 75] and list(y) == pytest.approx([2.0, 1.0]) and figures[0].axes[0].get_xscale() == "log"
    assert sweep_plots.figure_network_size(rows[1:], tmp_path / "none.png") is None  # one size of each


def test_a_number_swept_in_some_rows_only_is_drawn_over_those_rows(monkeypatch, tmp_path):
    """A multirun of two rules' grids: η′ in one job's cells, Γ in the other's; each is a numeric
    swept key and its figure has the rows that have it, labelled by what else those rows sweep."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _captured(monkeypatch, sweep_plots)

    def row(overrides, rms):
        return {"job": str(rms), "status": "ok", "overrides": overrides,
                "metrics": {"rms_cartesian_error": {"mean": rms, "ci95": 0.0}}}

    rows = [row({"variant": "momentum", "learning.learning_rate": "0.002"}, 2.0),
            row({"variant": "momentum", "learning.learning_rate": "0.02"}, 3.0),
            row({"variant": "lyapunov", "learning.gamma": "1.0"}, 4.0),
            row({"variant": "lyapunov", "learning.gamma": "10.0"}, 5.0)]
    assert sweep_plots.numeric_swept_keys(rows) == ["learning.learning_rate", "learning.gamma"]
    sweep_plots.figure_sweep(rows, "learning.gamma", tmp_path / "gamma.png")
    (line,) = [c for c in figures[0].axes[0].lines if c.get_label() == "variant=lyapunov"]
    assert list(line.get_xdata()) == [1.0, 10.0] and list(line.get_ydata()) == pytest.approx([4000.0, 5000.0])
    assert figures[0].axes[0].get_xlabel() == "learning.gamma"  # no unit this library can vouch for: none shown


def _recording(steps: int = 50) -> dict:
    t = torch.linspace(0, 1, steps, dtype=torch.float64)
    q_d = torch.stack([torch.sin(t), torch.cos(t), t], 1)
    q = q_d[:, None] + 1e-4
    position_d = torch.stack([t, t, t], 1)
    return {"time": t, "q": q, "q_d": q_d, "e": q_d[:, None] - q, "position": position_d[:, None] + 1e-4,
            "position_d": position_d}


def test_the_tracking_figure_draws_the_desired_path_over_the_actual_one_and_its_legends_off_the_axes(monkeypatch,
                                                                                                     tmp_path):
    from neurosmc.plots import paper_figures

    figures = _captured(monkeypatch, paper_figures)
    paper_figures.figure_tracking(_recording(), "Fig. 6", tmp_path / "fig6.png")
    fig = figures[0]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None
        assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer)), ax.get_title()
    joint_angles = fig.axes[1]
    lines = joint_angles.get_lines()
    desired = [i for i, line in enumerate(lines) if line.get_linestyle() == "--"]
    actual = [i for i, line in enumerate(lines) if line.get_linestyle() == "-"]
    assert len(desired) == len(actual) == 3
    assert min(desired) > max(actual)  # drawn after: on top, visible where tracking is good
    assert all(matplotlib.colors.to_hex(lines[i].get_color()) == "#000000" for i in desired)


def test_plot_of_one_configuration_puts_the_end_effector_where_the_kinematics_do(tmp_path, paper_arm):
    q = torch.tensor([0.3, 0.8, -1.1], dtype=torch.float64)
    fig = plot_configuration(paper_arm, q)
    ax = fig.axes[0]
    marker = [line for line in ax.get_lines() if line.get_label() == "end effector"][0]
    x, y, z = (float(v[0]) for v in marker.get_data_3d())
    expected = paper_arm.end_effector_position(q[None])[0]  # pytorch-kinematics, an independent chain
    assert torch.allclose(torch.tensor([x, y, z], dtype=torch.float64), expected, atol=1e-9)
    import matplotlib.pyplot as plt

    plt.close(fig)
    path = plot_configuration(paper_arm, q, tmp_path / "arm.png")
    assert path.stat().st_size > 5_000
    with pytest.raises(ValueError, match=r"q must be \(3,\)"):
        plot_configuration(paper_arm, torch.zeros(4))


def test_the_animation_follows_the_recorded_run(tmp_path, paper_arm):
    from PIL import Image

    from neurosmc.plots import animate_arm

    recording = _recording(40)
    path = animate_arm(paper_arm, [("SMC", recording), ("neuro-SMC", recording)], tmp_path / "arm.gif", fps=10)
    with Image.open(path) as gif:
        assert gif.n_frames == 11  # 1 s at 10 frames a second, both ends
        first = gif.convert("RGB").tobytes()
        gif.seek(gif.n_frames - 1)
        assert gif.convert("RGB").tobytes() != first  # the arm moved
    assert not list(tmp_path.glob(".*tmp*"))  # written whole, no temporary left


def test_the_kernel_cache_is_the_users_own_and_the_environment_moves_it(monkeypatch, tmp_path):
    from neurosmc.codegen import torch_api

    monkeypatch.delenv("NEUROSMC_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if not __import__("sys").platform.startswith(("win", "darwin")):
        assert torch_api.cache_dir() == tmp_path / "xdg" / "neurosmc"
    monkeypatch.setenv("NEUROSMC_CACHE_DIR", str(tmp_path / "mine"))
    assert torch_api.cache_dir() == tmp_path / "mine"
    assert "torchinductor" not in str(torch_api.cache_dir())


def test_the_objective_a_sweeper_minimises_is_infinite_where_a_seed_was_lost():
    """The mean over the seeds (and over the joints of a per-joint metric); inf for a lost seed
    or a failed job, so a setting cannot win on the seeds it kept; an unknown metric named."""
    document = {"diverged": 0, "rms_cartesian_error": {"mean": 0.002}, "rms_joint_error": {"mean": [1.0, 2.0, 6.0]}}
    assert objective(document) == 0.002
    assert objective(document, "rms_joint_error") == 3.0
    assert objective({**document, "diverged": 1}) == math.inf and objective(None) == math.inf
    assert objective({**document, "rms_joint_error": {"mean": [1.0, None, 2.0]}}, "rms_joint_error") == math.inf
    with pytest.raises(ValueError, match="'rms_error' is not a metric of this run; one of: rms_cartesian_error, "
                                         "rms_joint_error"):
        objective(document, "rms_error")


def test_a_sweep_of_two_keys_is_also_a_pivot_of_its_headlines_saying_what_was_lost(tmp_path):
    from neurosmc.metrics.sweep import write_pivot

    def metrics(error, chattering, diverged=0):
        return {"rms_cartesian_error": {"mean": error}, "chattering": {"mean": chattering}, "diverged": diverged,
                "num_seeds": 4}

    rows = [{"job": "0", "overrides": {"variant": "a", "plant": "p"}, "metrics": metrics(0.002, [1.0, 3.0])},
            {"job": "1", "overrides": {"variant": "a", "plant": "q"}, "metrics": metrics(0.004, [2.0, 2.0], 1)},
            {"job": "2", "overrides": {"variant": "b", "plant": "p"}, "metrics": metrics(None, None, 4)},
            {"job": "3", "overrides": {"variant": "b", "plant": "q"}, "metrics": None}]
    text = write_pivot(tmp_path, rows).read_text()
    assert "| variant | p | q |" in text
    assert "| a | 2 | 4 (1 of 4 lost) |" in text and "| b | all lost | failed |" in text  # mm
    rows[0]["metrics"]["track"] = {"on_track_fraction": 0.5}
    assert "| a | 2 (2 of 4 on track) | 4 (1 of 4 lost) |" in write_pivot(tmp_path, rows).read_text()
    assert "| a | 2 | 2 (1 of 4 lost) |" in text  # the chattering's mean over the joints
    assert write_pivot(tmp_path / "x", rows[:2]) is None  # one key swept: no pivot


def test_a_two_key_sweep_is_drawn_as_bars_a_panel_per_plant_the_lost_hatched_and_named(monkeypatch, tmp_path):
    """pivot.png: a panel per value of the key with fewer values, a bar per value of the other (their
    shared prefix left off), each bar the error in mm; a run that lost seeds or the track hatched
    with what it lost, a failed one named; a one-key sweep draws nothing. Many points of a two-key
    sweep put its trade-off in the same panels."""
    from neurosmc.plots import sweep as sweep_plots

    figures = _captured(monkeypatch, sweep_plots)

    def metrics(error, on=1.0):
        return {"rms_cartesian_error": {"mean": error}, "chattering": {"mean": [1.0, 3.0]}, "diverged": 0,
                "num_seeds": 4, "track": {"on_track_fraction": on}}

    variants = [f"baselines/c{i}" for i in range(9)]
    rows = [{"job": f"{v}{p}", "status": "ok", "overrides": {"variant": v, "plant": p},
             "metrics": None if (v, p) == ("baselines/c8", "q") else metrics(1e-3 * (i + 1), 0.5 if i == 0 else 1.0)}
            for i, v in enumerate(variants) for p in ("p", "q")]
    assert sweep_plots.figure_pivot(rows, tmp_path / "pivot.png") == tmp_path / "pivot.png"
    left, right = figures[0].axes
    assert left.get_title() == "plant=p" and right.get_title() == "plant=q"
    assert [t.get_text() for t in left.get_yticklabels()] == [f"c{i}" for i in range(9)]
    widths = [patch.get_width() for patch in left.patches]
    assert widths == pytest.approx([float(i + 1) for i in range(9)])  # mm
    assert left.patches[0].get_hatch() == "//" and left.patches[1].get_hatch() is None
    assert " 2 of 4 on track" in [t.get_text() for t in left.texts] and " failed" in [t.get_text() for t in right.texts]
    assert sweep_plots.figure_pivot([r for r in rows if r["overrides"]["plant"] == "p"], tmp_path / "x.png") is None
    sweep_plots.figure_tradeoff(rows, tmp_path / "tradeoff.png")  # 17 points: a panel per plant
    assert [ax.get_title() for ax in figures[1].axes] == ["plant=p", "plant=q"]
    assert "c3" in [t.get_text() for t in figures[1].axes[0].texts]
