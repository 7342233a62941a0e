"""The closed loop against an independent one (tests/numpy_loop.py: Pinocchio's ABA for the arm,
NumPy for the rest, one seed at a time), on both paths: the SMC of eq. (17) as neuro-SMC runs it
without a network, and neuro-SMC by reference compensation (eq. 20) with the RBF-like network
(eqs. 6-7) learning by the momentum rule (eqs. 22-26), written here from the equations."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend
from numpy_loop import closed_loop, moving_starts

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction, asset_path
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.trajectories import SlantedCircle

SAMPLES, SEEDS, DT = 40, 2, 1e-3
LAM, KC, KS, RATE, MOMENTUM = 10.0, 1.0, 100.0, 0.002, 0.9


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


def _smc(k, e, ed, q_d, qd_d, qdd_d, state):
    s = ed + LAM * e  # eq. (3)
    return KC * s + KS * np.sign(s), state  # eq. (17)


def _neuro_smc(hidden_weight, hidden_offset):
    """Eq. (20) with the RBF-like network of eqs. (6)-(7) (its hidden map the seed's draw) and the
    momentum rule of eqs. (25)-(26): τ = v + Kc λ q_n, Δw = η' (∂q_n/∂w)ᵀ Kc v, w += Δw + α Δw(t−1)."""

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        w, b, dw_last, db_last = state
        u = np.concatenate([q_d, qd_d, qdd_d])
        psi = np.tanh(0.5 * (hidden_weight @ u + hidden_offset))  # eq. (6)
        q_n = psi @ w + b  # eq. (7)
        s = ed + LAM * e
        v = KC * s + KS * np.sign(s)  # eq. (22)
        tau = v + KC * LAM * q_n  # eq. (20)
        signal = KC * v  # eq. (25): ∂q_n/∂w_jk = ψ_j, ∂q_n/∂b_k = 1
        dw, db = RATE * np.outer(psi, signal), RATE * signal
        return tau, (w + dw + MOMENTUM * dw_last, b + db + MOMENTUM * db_last, dw, db)  # eq. (26)

    return law


def _run(paper_arm, reference, fast, with_network):
    q0, qd0 = moving_starts(SEEDS)
    controller = NeuroSlidingModeController(lam=LAM, Kc=KC, Ks=KS)
    network = stacked(RBFLikeNetwork, list(range(SEEDS)), controller.input_size(3), 3) if with_network else None
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, controller,
                      SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2,
                                         backend=backend(fast)), q0, qd0, batch=SEEDS,
                      network=network, learning=MomentumFeedbackLearning(RATE, MOMENTUM) if with_network else None,
                      observers=[recorder])
    assert result.path == ("fused" if fast else "eager")
    return result, recorder.data, network


def _oracle(reference, law_of_seed, state_of_seed):
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    return [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, law_of_seed(b),
                        state_of_seed(b), qd0=qd0[b].numpy()) for b in range(SEEDS)]


def _stacked(runs, index):
    return torch.tensor(np.stack([r[index] for r in runs], 1 if index < 2 else 0))


@pytest.mark.parametrize("fast", ["auto", False])
def test_smc_without_a_network_is_eq_17_on_pinocchios_arm(paper_arm, reference, fast):
    result, data, _ = _run(paper_arm, reference, fast, with_network=False)
    runs = _oracle(reference, lambda b: _smc, lambda b: None)
    assert_round_off(data["e"], _stacked(runs, 0), 1e-9, "e")
    assert_round_off(data["tau"], _stacked(runs, 1), 1e-9, "tau")
    assert_round_off(result.q, _stacked(runs, 2), 1e-9, "final q")


@pytest.mark.parametrize("fast", ["auto", False])
def test_neuro_smc_learning_online_matches_the_equations_on_pinocchios_arm(paper_arm, reference, fast):
    result, data, network = _run(paper_arm, reference, fast, with_network=True)
    hidden = [(network.input_weight[b].numpy(), network.input_offset[b].numpy()) for b in range(SEEDS)]
    zeros = (np.zeros((6, 3)), np.zeros(3), np.zeros((6, 3)), np.zeros(3))
    runs = _oracle(reference, lambda b: _neuro_smc(*hidden[b]), lambda b: zeros)
    assert_round_off(data["e"], _stacked(runs, 0), 1e-9, "e")
    assert_round_off(data["tau"], _stacked(runs, 1), 1e-9, "tau")
    assert_round_off(result.q, _stacked(runs, 2), 1e-9, "final q")
    weights = torch.tensor(np.stack([r[4][0] for r in runs]))
    assert float(weights.abs().max()) > 1e-4  # it learned
    assert_round_off(network.weight.detach(), weights, 1e-9, "learned weights")
    assert_round_off(network.bias.detach(), torch.tensor(np.stack([r[4][1] for r in runs])), 1e-9, "learned biases")
