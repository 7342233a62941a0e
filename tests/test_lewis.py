"""Lewis, Yesildirek & Liu 1996's NN controller (controller=lewis, learning=lewis): in closed loop on
the paper's arm against a NumPy loop written here from their controller and tuning laws (Theorem
3.1) for a two-layer tanh network, on Pinocchio's dynamics, one seed at a time with its own initial
weights, on both paths; the fixed-hidden-layer case; bad input refused in one line; one override."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend
from numpy_loop import closed_loop, moving_starts
from torch import nn

from neurosmc.control import LewisController
from neurosmc.experiment import build_reference
from neurosmc.learning import LewisLearning
from neurosmc.networks import MLPNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.trajectories import SlantedCircle

SAMPLES, SEEDS, DT = 60, 3, 1e-3
URDF = asset_path("three_link_rods.urdf")
LAM, KZ, Z_B, F, G, KAPPA = 10.0, 0.5, 5.0, 2000.0, 300.0, 0.2
KV = torch.tensor([[60.0], [90.0], [120.0]], dtype=torch.float64)  # K_v per seed


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


def _lewis(kv, weights, final):
    """Their controller and laws, written from the paper: x̃ the scaled (e, ė, q_d, q̇_d, q̈_d) (the
    network's own input scaling), z = x̃V + b_V, σ = tanh z, σ' = 1 − σ², f̂ = Wᵀσ + b_W, r = ė + λe,
    τ = f̂ + K_v r + K_z(‖Z‖_F + Z_B) r (‖Z‖ of this sample's weights), then
    Ẇ = F σ rᵀ − F (σ' ⊙ z) rᵀ − κF‖r‖W, ḃ_W = F r − κF‖r‖b_W,
    V̇ = G x̃ (σ' ⊙ W r)ᵀ − κG‖r‖V, ḃ_V = G (σ' ⊙ W r) − κG‖r‖b_V, each times dt; the last weights
    into ``final``."""
    centre, half = weights["input_centre"], weights["input_half_width"]

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        v, bv, w, bw = state
        x = (np.concatenate([e, ed, q_d, qd_d, qdd_d]) - centre) / half
        z = x @ v + bv
        sigma = np.tanh(z)
        slope = 1 - sigma ** 2
        r = ed + LAM * e
        norm = np.sqrt(sum((a ** 2).sum() for a in state))
        tau = sigma @ w + bw + kv * r + KZ * (norm + Z_B) * r
        size = np.linalg.norm(r)
        back = slope * (w @ r)
        new = (v + DT * G * (np.outer(x, back) - KAPPA * size * v),
               bv + DT * G * (back - KAPPA * size * bv),
               w + DT * F * (np.outer(sigma, r) - np.outer(slope * z, r) - KAPPA * size * w),
               bw + DT * F * (r - KAPPA * size * bw))
        final["weights"] = new
        return tau, new

    return law


def _weights(network, b):
    named = dict([*network.named_parameters(), *network.named_buffers()])
    return {name: named[name][b].detach().numpy().copy() for name in named}


@pytest.mark.parametrize("fast", [True, False])
def test_lewis_controller_and_laws_are_their_equations_in_closed_loop(paper_arm, reference, fast):
    network = stacked(functools.partial(MLPNetwork, hidden=[8], init_scale=1.5), range(SEEDS), 15, 3)
    network.bias1.data += 0.1 * torch.randn_like(network.bias1)  # thresholds not at 0: their Taylor term sees them
    start = [_weights(network, b) for b in range(SEEDS)]
    controller = LewisController(lam=LAM, Kv=KV, Kz=KZ, Z_B=Z_B)
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    q0, qd0 = moving_starts(SEEDS)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, controller,
                      SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend(fast)), q0, qd0,
                      batch=SEEDS, network=network, learning=LewisLearning(F, G, KAPPA, DT), observers=[recorder])
    assert result.path == ("fused" if fast else "eager")
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    runs, finals = [], []
    for b in range(SEEDS):
        w, final = start[b], {}
        runs.append(closed_loop(URDF, q0[b].numpy(), q_d, qd_d, qdd_d, _lewis(float(KV[b]), w, final),
                                (w["weight1"], w["bias1"], w["weight_out"], w["bias_out"]), dt=DT, qd0=qd0[b].numpy()))
        finals.append(final["weights"])
    torques = torch.tensor(np.stack([r[1] for r in runs], 1))  # (T, B, n)
    assert float(torques.abs().max()) > 1.0
    assert_round_off(recorder.data["tau"], torques, 1e-9, "tau")
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    for name, i in (("weight1", 0), ("bias1", 1), ("weight_out", 2), ("bias_out", 3)):
        learned = torch.tensor(np.stack([f[i] for f in finals]))
        assert float(learned.sub(torch.tensor(np.stack([s[name] for s in start]))).abs().max()) > 1e-6, name
        assert_round_off(getattr(network, name).detach(), learned, 1e-9, name)


def test_a_fixed_hidden_layer_makes_it_the_one_layer_law(paper_arm, reference):
    """The RBF-like network's hidden layer is fixed: no Taylor term, Ẇ = F(σ rᵀ − κ‖r‖W): the step
    the rule takes equals that, from the hidden layer the network reports."""
    from neurosmc.networks import RBFLikeNetwork
    from neurosmc.simulation.control_sample import network_forward

    network = stacked(RBFLikeNetwork, range(2), 9, 3)
    rule = LewisLearning(F, G, KAPPA, DT).seeing_network(network.output_layer())
    params = {k: v.detach() + 0.01 * torch.randn_like(v) for k, v in network.named_parameters()}
    u = torch.randn(2, 9, dtype=torch.float64)
    r = torch.randn(2, 3, dtype=torch.float64)
    _, pullback = torch.func.vjp(lambda p: network_forward(network, p, u), params)
    (grads,) = pullback(r)
    terms = rule.tuning_terms(lambda p: network_forward(network, p, u), params, r, grads)
    sigma = network.per_seed("hidden", u)  # (B, H)
    size = r.norm(dim=-1)[:, None, None]
    expected = sigma[:, :, None] * r[:, None, :] - KAPPA * size * params["weight"]
    assert_round_off(terms["weight"], expected, 1e-12, "weight")
    new, _ = rule.update(params, terms, rule.initial_memory(params))
    assert_round_off(new["weight"], params["weight"] + DT * F * expected, 1e-12, "step")


class _NoOutputLayer(nn.Module):
    def __init__(self, n_inputs, n_outputs):
        super().__init__()
        self.a = nn.Parameter(torch.zeros(n_inputs, n_outputs, dtype=torch.float64))

    def forward(self, u):
        return torch.tanh(u @ self.a)


@pytest.mark.parametrize(("make", "said"), [
    (lambda: LewisLearning(output_rate=0.0), "learning.output_rate must be a positive number"),
    (lambda: LewisLearning(hidden_rate=-1.0), "learning.hidden_rate must be a positive number"),
    (lambda: LewisLearning(kappa=-0.1), "learning.kappa must be a non-negative number"),
    (lambda: LewisController(Kv=0.0), "gain Kv must be positive"),
    (lambda: LewisController(Kz=-1.0), "gain Kz must be finite and non-negative"),
    (lambda: LewisController(network_inputs="state"), "network_inputs must be one of"),
    (lambda: stacked(_NoOutputLayer, range(2), 15, 3).output_layer(), "does not say which parameters are its output"),
])
def test_bad_input_is_one_line(make, said):
    with pytest.raises(ValueError, match=said) as caught:
        make()
    assert "\n" not in str(caught.value)


def test_lewis_runs_from_one_override_fused_on_track():
    report = run(from_overrides(["variant=baselines/lewis", "sim.num_seeds=2", "sim.duration=0.5", "logger=none",
                                 "figures=false"]), progress=False)
    assert report.execution["path"] == "fused"
    metrics = report.slices[0].metrics
    assert metrics["diverged"] == 0 and max(metrics["rms_joint_error"]["mean"]) < 0.05, metrics["rms_joint_error"]
