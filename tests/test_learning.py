"""The online learning rule (eqs. 22-26) against a hand computation, and its effect in closed loop."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.control import NeuroSlidingModeController
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.simulation import Plant, SimulationSettings, simulate
from neurosmc.trajectories import JointReference

I, H, K = 4, 6, 3


def np_psi(x):
    return (1.0 - np.exp(-x)) / (1.0 + np.exp(-x))  # eq. (6)


def hidden_np(net: RBFLikeNetwork, u: np.ndarray) -> np.ndarray:
    """(B, H) hidden outputs, each seed through its own fixed map."""
    V = net.input_weight.numpy()
    c = net.input_offset.numpy()
    return np.stack([np_psi(V[b] @ u[b] + c[b]) for b in range(u.shape[0])])


def step(learning, net, u: np.ndarray, err: np.ndarray, active=None):
    q_n = net(torch.tensor(u))
    learning.step(net, q_n, torch.tensor(err), None if active is None else torch.tensor(active))


def params(net):
    return net.weight.detach().numpy().copy(), net.bias.detach().numpy().copy()


def test_two_steps_match_eqs_25_26():
    rate, alpha = 0.01, 0.9
    net = stacked(RBFLikeNetwork, [3, 8], n_inputs=I, n_outputs=K, hidden_units=H, hidden_map="random")
    learning = MomentumFeedbackLearning(learning_rate=rate, momentum=alpha)
    rng = np.random.default_rng(0)
    u0, u1 = rng.normal(size=(2, I)), rng.normal(size=(2, I))
    err0, err1 = rng.normal(size=(2, K)) * 5, rng.normal(size=(2, K)) * 5  # Kc v of each sample

    # dq_n,k / dw_jk = psi_j, dq_n,k / db_k = 1, so eq. (25): dw_jk = rate psi_j (Kc v)_k
    psi0, psi1 = hidden_np(net, u0), hidden_np(net, u1)
    dw0 = np.stack([rate * np.outer(psi0[b], err0[b]) for b in range(2)])
    db0 = rate * err0
    dw1 = np.stack([rate * np.outer(psi1[b], err1[b]) for b in range(2)])
    db1 = rate * err1

    step(learning, net, u0, err0)
    w1, b1 = params(net)
    np.testing.assert_allclose(w1, dw0, rtol=1e-12, atol=1e-15)  # previous dw is zero at the start
    np.testing.assert_allclose(b1, db0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(learning.last_update_norm.numpy(),
                               np.sqrt((dw0**2).sum((1, 2)) + (db0**2).sum(1)), rtol=1e-12)

    step(learning, net, u1, err1)
    w2, b2 = params(net)
    np.testing.assert_allclose(w2, w1 + dw1 + alpha * dw0, rtol=1e-12, atol=1e-15)  # eq. (26)
    np.testing.assert_allclose(b2, b1 + db1 + alpha * db0, rtol=1e-12, atol=1e-15)
    # each seed's step uses its own hidden map: seed 0's map on seed 1's data gives something else
    wrong = rate * np.outer(psi0[0], err0[1])
    assert not np.allclose(w1[1], wrong)

    # reset forgets the momentum: a third step from w2 is w2 + dw(2) only
    learning.reset(net)
    step(learning, net, u0, err0)
    w3, b3 = params(net)
    np.testing.assert_allclose(w3, w2 + dw0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(b3, b2 + db0, rtol=1e-12, atol=1e-15)


def test_inactive_seed_keeps_its_weights():
    net = stacked(RBFLikeNetwork, [1, 2], n_inputs=I, n_outputs=K, hidden_units=H)
    learning = MomentumFeedbackLearning(learning_rate=0.01, momentum=0.9)
    rng = np.random.default_rng(1)
    u, err = rng.normal(size=(2, I)), rng.normal(size=(2, K))
    step(learning, net, u, err)  # both learn once
    w_before, b_before = params(net)
    for _ in range(3):
        step(learning, net, rng.normal(size=(2, I)), rng.normal(size=(2, K)), active=[True, False])
    w_after, b_after = params(net)
    np.testing.assert_array_equal(w_after[1], w_before[1])
    np.testing.assert_array_equal(b_after[1], b_before[1])
    assert np.abs(w_after[0] - w_before[0]).max() > 1e-4
    assert learning.last_update_norm[1] == 0


def test_per_seed_learning_rate():
    net = stacked(RBFLikeNetwork, [5, 6], n_inputs=I, n_outputs=K, hidden_units=H)
    learning = MomentumFeedbackLearning(learning_rate=torch.tensor([0.0, 0.02], dtype=torch.float64), momentum=0.5)
    rng = np.random.default_rng(2)
    u, err = rng.normal(size=(2, I)), rng.normal(size=(2, K))
    step(learning, net, u, err)
    w, b = params(net)
    assert np.all(w[0] == 0) and np.all(b[0] == 0)
    np.testing.assert_allclose(w[1], 0.02 * np.outer(hidden_np(net, u)[1], err[1]), rtol=1e-12)
    np.testing.assert_allclose(b[1], 0.02 * err[1], rtol=1e-12)
    # a rate vector of the wrong length is refused
    bad = MomentumFeedbackLearning(learning_rate=torch.tensor([0.1, 0.1, 0.1]))
    with pytest.raises(ValueError):
        step(bad, net, u, err)


@pytest.mark.parametrize("kwargs", [{"learning_rate": -1e-3}, {"learning_rate": torch.tensor([0.1, -0.1])},
                                    {"learning_rate": float("nan")}, {"momentum": -0.1}, {"momentum": 1.0},
                                    {"momentum": 1.5}])
def test_invalid_arguments(kwargs):
    with pytest.raises(ValueError):
        MomentumFeedbackLearning(**kwargs)


class FeedbackRecorder:
    def start(self, num_samples, batch, n_joints):
        self.v, self.q_n = [], []

    def on_sample(self, sample):
        self.v.append(sample.control.feedback.clone())
        self.q_n.append(sample.q_n.clone())


def test_learning_takes_over_the_gravity_load(paper_arm):
    """Holding the paper's q0 against gravity with the paper's gains (λ = 10, Kc = 1, Ks = 100).

    Without learning the feedback v = Kc s + Ks sgn(s) carries the whole gravity torque on average
    (it chatters at |v| ≈ Ks, so its time average is the load it carries). With learning the network
    takes the load over, Kc λ q_n → G(q0), and the time average of v goes to about zero.
    Measured (1 s, 3 seeds): |mean v| over the last 0.5 s, no learning (1e-4, 47.65, 9.30);
    learning ≤ (0.40, 0.012, 0.010); Kc λ q_n within 0.2 N·m of G = (0, 47.85, 9.25).
    """
    dt, duration = 1e-3, 1.0
    T = round(duration / dt)
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    zeros = torch.zeros(T, 3, dtype=torch.float64)
    reference = JointReference(time=torch.arange(T, dtype=torch.float64) * dt, q=q0.repeat(T, 1), qd=zeros,
                               qdd=zeros, position=None)
    settings = SimulationSettings(dt=dt, duration=duration, plant_dt=dt, integrator="semi_implicit_euler")
    plant = Plant(paper_arm, None)
    gravity = paper_arm.gravity(q0[None])[0].numpy()
    assert gravity[1] > 40 and gravity[2] > 5  # a real load on joints 2 and 3

    lam, kc = 10.0, 1.0
    last = round(0.5 / dt)
    runs = {}
    for name, learning in (("learning", MomentumFeedbackLearning()), ("fixed", None)):
        controller = NeuroSlidingModeController(lam=lam, Kc=kc, Ks=100.0)
        network = stacked(RBFLikeNetwork, [0, 1, 2], n_inputs=9, n_outputs=3)
        rec = FeedbackRecorder()
        result = simulate(plant, reference, controller, settings, q0, network=network, learning=learning,
                          observers=[rec])
        assert not bool(result.diverged.any())
        v = torch.stack(rec.v)[-last:].numpy()  # (last, B, n)
        q_n = torch.stack(rec.q_n)[-last:].numpy()
        runs[name] = (v, q_n)

    v_fixed, qn_fixed = runs["fixed"]
    v_learn, qn_learn = runs["learning"]
    assert np.all(qn_fixed == 0)
    # without learning, the feedback carries gravity on average
    np.testing.assert_allclose(v_fixed.mean(0), np.broadcast_to(gravity, (3, 3)), atol=1.0)
    # with learning, the load the feedback carries is much smaller (measured ratio ~0.01)
    burden_fixed = np.linalg.norm(v_fixed.mean(0), axis=-1)  # (B,)
    burden_learn = np.linalg.norm(v_learn.mean(0), axis=-1)
    assert np.all(burden_learn < 0.1 * burden_fixed), (burden_learn, burden_fixed)
    # ... because the network carries it: Kc λ q_n ≈ G(q0) (measured within 0.2 N·m)
    np.testing.assert_allclose((kc * lam * qn_learn).mean(0), np.broadcast_to(gravity, (3, 3)), atol=2.0)


# --- the law of the stability proof, eq. (35) ----------------------------------------------------

def _lyapunov_step(rule, net, u, control):
    """One update of ``rule`` on ``net`` through the closed loop's own pure functions."""
    from neurosmc.simulation.control_sample import network_forward

    params = {k: p.detach() for k, p in net.named_parameters()}
    q_n, pullback = torch.func.vjp(lambda p: network_forward(net, p, u), params)
    (grads,) = pullback(rule.signal(control))
    return rule.update(params, grads, rule.initial_memory(params), None)


def test_lyapunov_step_is_eq_35_for_the_papers_network():
    """Ŵ += Γ dt ψ (λ Kc s)ᵀ and b̂ += Γ dt λ Kc s, ψ the hidden outputs computed independently."""
    from neurosmc.learning import LyapunovLearning

    gamma, dt, lam, kc = 3.0, 1e-3, 10.0, np.array([1.0, 2.0, 0.5])
    net = stacked(RBFLikeNetwork, [3, 8], n_inputs=9, n_outputs=3)
    controller = NeuroSlidingModeController(lam=lam, Kc=kc.tolist())
    rng = np.random.default_rng(2)
    u = torch.tensor(rng.normal(size=(2, 9)))
    e, ed = torch.tensor(rng.normal(size=(2, 3))) * 1e-2, torch.tensor(rng.normal(size=(2, 3))) * 1e-1
    control = controller(e, ed, net(u))
    params, memory = _lyapunov_step(LyapunovLearning(gamma, dt), net, u, control)
    s = (ed + lam * e).numpy()
    psi = hidden_np(net, u.numpy())
    expected = np.stack([gamma * dt * np.outer(psi[b], lam * kc * s[b]) for b in range(2)])
    np.testing.assert_allclose(params["weight"].numpy(), expected, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(params["bias"].numpy(), gamma * dt * lam * kc * s, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(memory["weight"].numpy(), expected, rtol=1e-12, atol=1e-18)


def test_lyapunov_with_gamma_zero_is_the_fixed_network(paper_arm):
    from neurosmc.experiment import build_reference
    from neurosmc.learning import LyapunovLearning
    from neurosmc.trajectories import SlantedCircle

    settings = SimulationSettings(duration=0.2)
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    reference = build_reference(paper_arm, SlantedCircle(), settings, q0)
    runs = []
    for rule in (LyapunovLearning(0.0), None):
        network = stacked(RBFLikeNetwork, [0, 1, 2], n_inputs=9, n_outputs=3)
        runs.append((simulate(Plant(paper_arm), reference, NeuroSlidingModeController(), settings, q0,
                              network=network, learning=rule), network))
    (zero, net_zero), (fixed, net_fixed) = runs
    assert zero.path == fixed.path == "fused"
    assert torch.equal(zero.q, fixed.q) and torch.equal(net_zero.weight, net_fixed.weight)
    moved = LyapunovLearning(50.0)  # and a positive Γ learns
    network = stacked(RBFLikeNetwork, [0, 1, 2], n_inputs=9, n_outputs=3)
    simulate(Plant(paper_arm), reference, NeuroSlidingModeController(), settings, q0, network=network, learning=moved)
    assert network.weight.abs().max() > 0


@pytest.mark.parametrize("kwargs", [{"gamma": -1.0}, {"gamma": float("nan")}, {"dt": 0.0}])
def test_lyapunov_invalid_arguments(kwargs):
    from neurosmc.learning import LyapunovLearning

    with pytest.raises(ValueError):
        LyapunovLearning(**kwargs)


def test_a_rate_per_second_is_the_step_per_sample_times_dt_and_the_paper_s_at_1_ms():
    """learning.rate_per=second: each sample's step is learning_rate · dt (so 2.0 per second is the
    paper's 0.002 per sample at 1 ms, and halving dt halves the step); per sample it is the rate
    itself whatever dt; a run with 2.0 per second at 1 ms is the default run, number for number."""
    from neurosmc.run import from_overrides, run

    per_second = MomentumFeedbackLearning(learning_rate=2.0, rate_per="second", dt=5e-4)
    assert float(per_second.learning_rate) == 2.0 * 5e-4
    assert float(MomentumFeedbackLearning(learning_rate=0.002, dt=5e-4).learning_rate) == 0.002
    scaled = per_second.per_seed_scaled(torch.tensor([0.0, 1.0], dtype=torch.float64))
    assert scaled.learning_rate.tolist() == [0.0, 2.0 * 5e-4] and scaled.rate_per == "second"
    base = ["sim.num_seeds=2", "sim.duration=0.3", "logger=none", "figures=false"]
    paper = run(from_overrides(base), progress=False).slices[0].metrics
    seconds = run(from_overrides([*base, "learning.rate_per=second", "learning.learning_rate=2.0"]),
                  progress=False).slices[0].metrics
    assert seconds["rms_joint_error"]["per_seed"] == paper["rms_joint_error"]["per_seed"]
    with pytest.raises(ValueError, match="learning.rate_per must be one of sample, second, got 'minute'"):
        MomentumFeedbackLearning(rate_per="minute")
