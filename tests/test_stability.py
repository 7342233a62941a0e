"""The stability monitors (eqs. 5, 10, 16, 19, 39): each sample's V = ½ sᵀ D s, sᵀṡ and the margin
k_m − ‖Δ‖∞ against Pinocchio with each seed's own inertial parameters, the run's monitors against
those samples, the fused kernel against the eager loop, and what the margin says of a gain."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend, oracle

from neurosmc.control import NeuroSlidingModeController, PDController, SlidingModeController
from neurosmc.experiment import build_plant, build_reference
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction
from neurosmc.simulation import SimulationSettings, Tap, fused_loop, simulate
from neurosmc.simulation.perturbations import draw_perturbations
from neurosmc.trajectories import SlantedCircle

pin = oracle("pinocchio")

WIDTH = fused_loop.vector_width("double")
SEEDS = list(range(2 * WIDTH + 3))
FIELDS = ("q", "qd", "e", "ed", "tau", "switching", "surface", "active")


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.2), torch.tensor(PAPER_Q0))


class _Every:
    """Keeps every sample's fields and its stability quantities (an ``on_sample`` observer)."""

    def start(self, num_samples, batch, n):
        self.rows = []

    def on_sample(self, s):
        row = {name: s.field(name).clone() for name in FIELDS}
        row.update(qdd_d=s.qdd_d.clone(), **{k: v.clone() for k, v in s.stability_values().items()})
        self.rows.append(row)


def _plant(paper_arm, seeds=SEEDS):
    return build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=1.0,
                       mass_scale_std=0.2)


def _run(plant, reference, controller, fast, duration=0.2, observers=(), seeds=SEEDS):
    settings = SimulationSettings(dt=1e-3, duration=duration, backend=backend(fast))
    network = learning = None
    if controller.uses_network:
        network = stacked(RBFLikeNetwork, seeds=seeds, n_inputs=9, n_outputs=3)
        learning = MomentumFeedbackLearning()
    metrics = TrackingMetrics(settle_time=0.1)
    result = simulate(plant, reference, controller, settings, torch.tensor(PAPER_Q0), batch=len(seeds),
                      network=network, learning=learning, observers=[metrics, *observers])
    return result, metrics


def _pinocchio_arm(paper_arm, seed: int):
    """Pinocchio's model of the URDF with seed's mass scale and payload, as build_plant draws them."""
    from neurosmc.robot import asset_path

    perturb = draw_perturbations([seed], 0.3, 1.0, 0.2)
    scale, payload = float(perturb.mass_scale[0]), float(perturb.payload_mass[0])
    model = pin.buildModelFromUrdf(str(asset_path("three_link_rods.urdf")))
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(scale * inertia.mass, inertia.lever, scale * inertia.inertia)
    frame = model.frames[model.getFrameId("ee_link")]
    model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + pin.Inertia(
        payload, frame.placement.translation, np.zeros((3, 3)))
    return model, float(perturb.friction_scale[0, 0])


def test_each_samples_stability_quantities_match_pinocchio(paper_arm, reference):
    """V = ½ sᵀ D s, Δ = D(q̈_d + λė) + C(q̇_d + λe) + G + f − (τ − Ks sgn s), the margin and sᵀṡ (q̈
    by Pinocchio's ABA under τ − f) for each seed's own masses and payload, at samples along a
    learning neuro-SMC run; and the run's monitors are those samples' max, min and fraction."""
    seeds = SEEDS[:4]
    plant = _plant(paper_arm, seeds)
    controller = NeuroSlidingModeController(lam=10.0, Kc=1.0, Ks=100.0)  # the paper's gains
    watch = _Every()
    _, metrics = _run(plant, reference, controller, False, observers=[watch], seeds=seeds)
    lam, k_m = 10.0, 100.0
    for b in range(len(seeds)):
        model, friction_scale = _pinocchio_arm(paper_arm, seeds[b])
        data = model.createData()
        for k in range(0, len(watch.rows), 7):
            row = {name: value.numpy() if name == "qdd_d" else value[b].numpy()  # q̈_d: (n,), shared
                   for name, value in watch.rows[k].items()}
            q, qd, e, ed, s = row["q"], row["qd"], row["e"], row["ed"], row["surface"]
            qd_d = qd + ed
            M = pin.crba(model, data, q).copy()
            M = np.triu(M) + np.triu(M, 1).T
            C = pin.computeCoriolisMatrix(model, data, q, qd).copy()
            G = pin.computeGeneralizedGravity(model, data, q).copy()
            f = friction_scale * np.sign(qd) * (np.abs(qd) + 1.0)  # eq. (41), k1 = k2 = 1 scaled
            tau_m = M @ (row["qdd_d"] + lam * ed) + C @ (qd_d + lam * e) + G  # eq. (5)
            delta = tau_m + f - (row["tau"] - row["switching"])
            qdd = pin.aba(model, data, q, qd, row["tau"] - f)
            s_dot = row["qdd_d"] - qdd + lam * ed
            np.testing.assert_allclose(row["lyapunov"], 0.5 * s @ M @ s, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(row["uncovered"], delta, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(row["margin"], k_m - np.abs(delta).max(), rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(row["sliding"], s @ s_dot, rtol=1e-9, atol=1e-9)
    rows = {name: torch.stack([r[name] for r in watch.rows]) for name in watch.rows[0]}  # (T, B, ...)
    assert rows["lyapunov"].shape == (200, len(seeds))
    assert bool(rows["active"].all())
    per_seed = metrics.per_seed()
    torch.testing.assert_close(per_seed["lyapunov_max"], rows["lyapunov"].amax(0), rtol=0, atol=0)
    torch.testing.assert_close(per_seed["lyapunov_final"], rows["lyapunov"][-1], rtol=0, atol=0)
    torch.testing.assert_close(per_seed["stability_margin"], rows["margin"].amin(0), rtol=0, atol=0)
    torch.testing.assert_close(per_seed["uncovered_max"], rows["uncovered"].abs().amax(-1).amax(0), rtol=0, atol=0)
    outside = rows["surface"].abs().amax(-1) > 0.01
    fraction = ((rows["sliding"] < 0) & outside).sum(0).double() / outside.sum(0).double()
    torch.testing.assert_close(per_seed["sliding_condition_fraction"], fraction, rtol=1e-15, atol=0)
    assert 0 < float(fraction.min()) < 1  # teeth: some samples hold the condition and some do not


@pytest.mark.parametrize("controller", [NeuroSlidingModeController(), SlidingModeController(), PDController()],
                         ids=type)
def test_the_monitors_and_stability_records_run_fused_as_eager(paper_arm, reference, controller):
    """Per-seed payloads and mass scales in the kernel's D; the monitors and a tap's stability
    fields of a subset of seeds equal the eager loop's."""

    class Stability:
        def start(self, num_samples, batch, n):
            self.blocks = []

        def tap(self):
            return Tap(fields=("lyapunov", "sliding", "margin", "uncovered"), every=3, seeds=(1, 2 * WIDTH + 1))

        def on_records(self, records):
            self.blocks.append({k: v.clone() for k, v in records.items() if k not in ("index", "time")})

    plant = _plant(paper_arm)
    fast_tap, eager_tap = Stability(), Stability()
    fast, fast_metrics = _run(plant, reference, controller, True, duration=0.05, observers=[fast_tap])
    eager, eager_metrics = _run(plant, reference, controller, False, duration=0.05, observers=[eager_tap])
    assert (fast.path, eager.path) == ("fused", "eager")
    names = ("lyapunov_max", "lyapunov_mean", "lyapunov_final", "sliding_condition_fraction", "stability_margin",
             "uncovered_max")
    for name in names:
        assert_round_off(fast_metrics.per_seed()[name], eager_metrics.per_seed()[name], msg=name)
    for name in ("lyapunov", "sliding", "margin", "uncovered"):
        got = torch.cat([block[name] for block in fast_tap.blocks])
        want = torch.cat([block[name] for block in eager_tap.blocks])
        assert_round_off(got, want, msg=name)
    assert torch.cat([block["uncovered"] for block in eager_tap.blocks]).shape == (17, 2, 3)


def test_the_margin_says_whether_the_switching_gain_covers_the_rest(paper_arm, reference):
    """SMC (eq. 17) leaves the whole arm's dynamics to Ks (eq. 19): a small Ks has a negative
    margin; Ks above the largest Δ a positive one. PD has no switching term: its margin is −‖Δ‖∞."""
    plant = build_plant(paper_arm, JointFriction(), [0])
    _, small = _run(plant, reference, SlidingModeController(Ks=5.0), False, seeds=[0])
    uncovered = float(small.per_seed()["uncovered_max"][0])
    assert float(small.per_seed()["stability_margin"][0]) == 5.0 - uncovered < 0  # k_m constant: min = k_m − max
    _, large = _run(plant, reference, SlidingModeController(Ks=4 * uncovered), False, seeds=[0])
    assert float(large.per_seed()["stability_margin"][0]) > 0
    _, pd = _run(plant, reference, PDController(), False, seeds=[0])
    assert float(pd.per_seed()["stability_margin"][0]) == -float(pd.per_seed()["uncovered_max"][0])


def test_a_run_without_monitors_reports_none(paper_arm, reference):
    plant = build_plant(paper_arm, JointFriction(), [0])
    settings = SimulationSettings(dt=1e-3, duration=0.02, backend="eager")
    metrics = TrackingMetrics(stability=False)
    simulate(plant, reference, SlidingModeController(), settings, torch.tensor(PAPER_Q0), observers=[metrics])
    assert "stability_margin" not in metrics.per_seed()
    with pytest.raises(ValueError, match="sliding_band"):
        TrackingMetrics(sliding_band=0.0)
