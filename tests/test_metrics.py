"""Aggregates over seeds and per-seed tracking metrics against numpy."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from neurosmc.control import ControlOutput
from neurosmc.metrics import TrackingMetrics, summarize, t_quantile_975
from neurosmc.simulation import Sample

# Student t 0.975 quantiles (two-sided 95%) from a printed table (NIST/SEMATECH e-Handbook 1.3.6.7.2;
# dof 1000: 1.962)
T_TABLE = {4: 2.776, 31: 2.040, 40: 2.021, 60: 2.000, 100: 1.984, 1000: 1.962}


@pytest.mark.parametrize("n", [5, 32, 61])
def test_summarize_matches_numpy(n):
    rng = np.random.default_rng(n)
    x = rng.normal(loc=3.0, scale=2.0, size=n)
    out = summarize(torch.tensor(x), torch.ones(n, dtype=torch.bool))
    mean = x.sum() / n
    std = math.sqrt(((x - mean) ** 2).sum() / (n - 1))
    ci = T_TABLE[n - 1] * std / math.sqrt(n)
    assert out["mean"] == pytest.approx(mean, rel=1e-12)
    assert out["std"] == pytest.approx(std, rel=1e-12)
    assert out["ci95"] == pytest.approx(ci, rel=1e-3)  # the table has 4 significant digits
    assert out["per_seed"] == pytest.approx(list(x), rel=1e-15)


def test_summarize_excludes_invalid_seeds_per_joint():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(7, 3))
    x[2] = 1e6  # a diverged seed's garbage
    x[5] = np.nan
    valid = np.array([True, True, False, True, True, False, True])
    out = summarize(torch.tensor(x), torch.tensor(valid))
    good = x[valid]  # 5 seeds
    mean = good.mean(0)
    std = np.sqrt(((good - mean) ** 2).sum(0) / 4)
    np.testing.assert_allclose(out["mean"], mean, rtol=1e-12)
    np.testing.assert_allclose(out["std"], std, rtol=1e-12)
    np.testing.assert_allclose(out["ci95"], 2.776 * std / np.sqrt(5), rtol=1e-3)
    assert out["per_seed"][2] is None and out["per_seed"][5] is None
    for b in (0, 1, 3, 4, 6):
        np.testing.assert_allclose(out["per_seed"][b], x[b], rtol=1e-15)


def test_summarize_single_valid_seed_has_no_ci():
    out = summarize(torch.tensor([4.0, 2.5, 9.0]), torch.tensor([False, True, False]))
    assert out["mean"] == 2.5
    assert out["ci95"] is None
    assert out["per_seed"] == [None, 2.5, None]


@pytest.mark.parametrize("dof", [4, 31, 40, 60, 100, 1000])
def test_t_quantile(dof):
    assert t_quantile_975(dof) == pytest.approx(T_TABLE[dof], abs=1e-3)


def test_t_quantile_small_dof_and_error():
    assert t_quantile_975(1) == pytest.approx(12.706, abs=1e-3)
    assert t_quantile_975(30) == pytest.approx(2.042, abs=1e-3)
    with pytest.raises(ValueError):
        t_quantile_975(0)


# ---- TrackingMetrics fed with hand-made samples ------------------------------------------------------

B, N, T = 2, 3, 4


def make_samples(with_position: bool, inactive_from: int | None):
    rng = np.random.default_rng(11)
    e = rng.normal(scale=0.01, size=(T, B, N))
    tau = rng.normal(scale=50.0, size=(T, B, N))
    pos = rng.normal(size=(T, B, 3))
    pos_d = rng.normal(size=(T, 3))
    active = np.ones((T, B), dtype=bool)
    if inactive_from is not None:
        active[inactive_from:, 1] = False
    samples = []
    zeros = torch.zeros(B, N, dtype=torch.float64)
    for k in range(T):
        tk = torch.tensor(tau[k])
        control = ControlOutput(tau=tk, feedback=tk, switching=zeros, surface=zeros)
        samples.append(Sample(
            index=k, time=k * 1e-3, q=torch.tensor(-e[k]), qd=zeros, q_d=zeros[0], qd_d=zeros[0],  # e = q_d − q
            e=torch.tensor(e[k]), ed=zeros,
            control=control, q_n=None, position=torch.tensor(pos[k]),
            position_d=torch.tensor(pos_d[k]) if with_position else None, active=torch.tensor(active[k]),
            update_norm=None,
        ))
    return samples, e, tau, pos, pos_d


def run_metrics(samples):
    m = TrackingMetrics()
    m.start(T, B, N)
    for s in samples:
        m.on_sample(s)
    return m


def test_tracking_metrics_all_active():
    samples, e, tau, pos, pos_d = make_samples(True, None)
    out = run_metrics(samples).per_seed()
    cart = np.sqrt(((pos_d[:, None, :] - pos) ** 2).sum(-1))  # (T, B)
    np.testing.assert_allclose(out["rms_joint_error"].numpy(), np.sqrt((e**2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(out["rms_cartesian_error"].numpy(), np.sqrt((cart**2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(out["max_cartesian_error"].numpy(), cart.max(0), rtol=1e-12)
    np.testing.assert_allclose(out["max_abs_torque"].numpy(), np.abs(tau).max(0), rtol=1e-12)
    # chattering: mean over the T-1 = 3 differences of |tau_k - tau_{k-1}|
    chat = sum(np.abs(tau[k] - tau[k - 1]) for k in range(1, T)) / 3
    np.testing.assert_allclose(out["chattering"].numpy(), chat, rtol=1e-12)
    assert out["rms_joint_error"].shape == (B, N) and out["rms_cartesian_error"].shape == (B,)


def test_tracking_metrics_without_cartesian_reference():
    samples, e, *_ = make_samples(False, None)
    out = run_metrics(samples).per_seed()
    assert "rms_cartesian_error" not in out and "max_cartesian_error" not in out
    np.testing.assert_allclose(out["rms_joint_error"].numpy(), np.sqrt((e**2).mean(0)), rtol=1e-12)


def test_tracking_metrics_seed_that_diverges():
    """Seed 1 is inactive from sample 2 on: it accumulates samples 0-1 only (one torque difference)."""
    samples, e, tau, pos, pos_d = make_samples(True, 2)
    m = run_metrics(samples)
    out = m.per_seed()
    cart = np.sqrt(((pos_d[:, None, :] - pos) ** 2).sum(-1))

    # seed 0: the whole run
    np.testing.assert_allclose(out["rms_joint_error"][0].numpy(), np.sqrt((e[:, 0] ** 2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(out["chattering"][0].numpy(),
                               np.abs(np.diff(tau[:, 0], axis=0)).mean(0), rtol=1e-12)
    # seed 1: samples 0 and 1 only
    np.testing.assert_allclose(out["rms_joint_error"][1].numpy(), np.sqrt((e[:2, 1] ** 2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(float(out["rms_cartesian_error"][1]), np.sqrt((cart[:2, 1] ** 2).mean()), rtol=1e-12)
    np.testing.assert_allclose(float(out["max_cartesian_error"][1]), cart[:2, 1].max(), rtol=1e-12)
    np.testing.assert_allclose(out["max_abs_torque"][1].numpy(), np.abs(tau[:2, 1]).max(0), rtol=1e-12)
    np.testing.assert_allclose(out["chattering"][1].numpy(), np.abs(tau[1, 1] - tau[0, 1]), rtol=1e-12)

    over = np.abs(e[:, 0]).max(1) >= 0.05  # seed 0's settling: after its last sample over the on-track bound
    settled = 0.0 if not over.any() else (np.nonzero(over)[0][-1] + 1) * 1e-3
    if over[-1]:
        assert math.isnan(float(out["settling_time"][0]))
    else:
        assert float(out["settling_time"][0]) == pytest.approx(settled, abs=1e-15)

    summary = m.summary()
    assert set(summary) == {"rms_joint_error", "rms_cartesian_error", "max_cartesian_error", "max_abs_torque",
                            "chattering", "settling_time"}
    for name, stat in summary.items():
        assert stat["per_seed"][1] is None, name
        assert stat["ci95"] is None, name  # one valid seed left
        np.testing.assert_allclose(stat["mean"], out[name][0].numpy(), rtol=1e-12)
    # restricted to seed 0 only, the same numbers
    sub = m.summary(slice(0, 1))
    np.testing.assert_allclose(sub["chattering"]["mean"], out["chattering"][0].numpy(), rtol=1e-12)
    assert sub["chattering"]["per_seed"][0] is not None and len(sub["chattering"]["per_seed"]) == 1


def test_on_track_judges_the_max_joint_error_after_settling():
    """From settle_time on, seed by seed: the largest |e| over joints and samples, and whether it
    stays under the threshold (earlier samples do not count; a seed off track need not diverge)."""
    samples, e, *_ = make_samples(True, None)
    times = [s.time for s in samples]
    settle = times[2]  # samples 2.. count
    m = TrackingMetrics(settle_time=settle, on_track_threshold=float(np.abs(e[2:]).max(-1).max(0).mean()))
    m.start(T, B, N)
    for s in samples:
        m.on_sample(s)
    out = m.per_seed()
    late = np.abs(e[2:]).max(-1).max(0)  # (B,)
    np.testing.assert_allclose(out["max_joint_error_settled"].numpy(), late, rtol=1e-12)
    np.testing.assert_array_equal(out["on_track"].numpy(), (late < m.on_track_threshold).astype(float))
    assert 0 < out["on_track"].sum() < B  # some on track, some off, none diverged
    short = TrackingMetrics(settle_time=times[-1] + 1.0)
    short.start(T, B, N)
    for s in samples:
        short.on_sample(s)
    assert "on_track" not in short.per_seed()  # a run that ends before settling judges nothing
    with pytest.raises(ValueError, match="on_track_threshold"):
        TrackingMetrics(on_track_threshold=0.0)


def test_the_compensations_size_is_its_max_and_its_value_at_each_seeds_last_sample():
    """max |q_n| per joint over the samples a seed was active, and |q_n| at its last one; absent
    without a network."""
    samples, *_ = make_samples(True, 2)  # seed 1 inactive from sample 2 on
    q_n = np.random.default_rng(5).normal(size=(T, B, N))
    with_network = [dataclasses.replace(s, q_n=torch.tensor(q_n[k])) for k, s in enumerate(samples)]
    out = run_metrics(with_network).per_seed()
    np.testing.assert_allclose(out["max_abs_compensation"][0].numpy(), np.abs(q_n[:, 0]).max(0), rtol=1e-12)
    np.testing.assert_allclose(out["max_abs_compensation"][1].numpy(), np.abs(q_n[:2, 1]).max(0), rtol=1e-12)
    np.testing.assert_allclose(out["final_abs_compensation"][0].numpy(), np.abs(q_n[-1, 0]), rtol=1e-12)
    np.testing.assert_allclose(out["final_abs_compensation"][1].numpy(), np.abs(q_n[1, 1]), rtol=1e-12)
    assert "max_abs_compensation" not in run_metrics(samples).per_seed()


def test_the_weight_norm_is_kept_at_the_last_sample_at_its_max_and_where_the_steady_window_starts():
    """‖w‖ after each sample's update: its value at a seed's last active sample, its max over the run
    and its value at the steady window's first sample; absent without learning."""
    samples, *_ = make_samples(True, 2)  # seed 1 inactive from sample 2 on
    norm = np.random.default_rng(6).uniform(1.0, 3.0, size=(T, B))
    learning = [dataclasses.replace(s, weight_norm=torch.tensor(norm[k])) for k, s in enumerate(samples)]
    m = TrackingMetrics(steady_from=samples[1].time)
    m.start(T, B, N)
    for s in learning:
        m.on_sample(s)
    out = m.per_seed()
    np.testing.assert_allclose(out["final_weight_norm"].numpy(), [norm[-1, 0], norm[1, 1]], rtol=1e-15)
    np.testing.assert_allclose(out["max_weight_norm"].numpy(), [norm[:, 0].max(), norm[:2, 1].max()], rtol=1e-15)
    np.testing.assert_allclose(out["steady_start_weight_norm"].numpy(), norm[1], rtol=1e-15)
    assert "final_weight_norm" not in run_metrics(samples).per_seed()
    assert {"final_weight_norm", "max_weight_norm", "steady_start_weight_norm"} <= set(m.names(N))


def test_the_weight_norm_metrics_agree_fused_and_eager():
    from neurosmc.run import from_overrides, run

    common = ["sim.duration=0.2", "sim.num_seeds=2", "figures=false", "logger=none"]
    fused = run(from_overrides([*common, "sim.backend=fused"])).document()
    eager = run(from_overrides([*common, "sim.backend=eager"])).document()
    for key in ("final_weight_norm", "max_weight_norm"):
        np.testing.assert_allclose(fused[key]["per_seed"], eager[key]["per_seed"], rtol=1e-9)
    assert all(m >= f > 0 for m, f in zip(eager["max_weight_norm"]["per_seed"], eager["final_weight_norm"]["per_seed"],
                                           strict=True))
