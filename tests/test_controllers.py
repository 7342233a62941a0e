"""Sliding mode control (eq. 17) and neuro-SMC by reference compensation (eqs. 20, 22) against numpy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neurosmc.control import NeuroSlidingModeController, SlidingModeController, sliding_surface

B, N = 7, 3


def random_errors(seed: int, lam: float):
    rng = np.random.default_rng(seed)
    e = rng.normal(scale=0.05, size=(B, N))
    ed = rng.normal(scale=0.5, size=(B, N))
    # row 5: s exactly zero on every joint (ed = -lam*e, so ed + lam*e == 0 in floating point)
    ed[5] = -(lam * e[5])
    # row 6: e = ed = 0 on joint 0 only
    e[6, 0] = ed[6, 0] = 0.0
    return e, ed


def np_sign(x):
    return np.where(x > 0, 1.0, np.where(x < 0, -1.0, 0.0))


def t(x):
    return torch.tensor(x, dtype=torch.float64)


def test_sliding_surface():
    e, ed = random_errors(0, 10.0)
    np.testing.assert_allclose(sliding_surface(t(e), t(ed), 10.0).numpy(), ed + 10.0 * e, rtol=1e-15)


@pytest.mark.parametrize(("lam", "Kc", "Ks"), [(10.0, 1.0, 100.0), (4.0, [1.0, 2.0, 3.0], [10.0, 20.0, 30.0])])
def test_smc_matches_eq17(lam, Kc, Ks):
    e, ed = random_errors(1, lam)
    kc = np.broadcast_to(np.asarray(Kc, dtype=float), (N,))
    ks = np.broadcast_to(np.asarray(Ks, dtype=float), (N,))
    s = ed + lam * e
    sgn = np_sign(s)
    assert np.all(sgn[5] == 0) and sgn[6, 0] == 0  # the exact-zero cases are really there
    tau = kc * (ed + lam * e) + ks * sgn

    out = SlidingModeController(lam=lam, Kc=Kc, Ks=Ks)(t(e), t(ed))
    np.testing.assert_allclose(out.tau.numpy(), tau, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out.feedback.numpy(), tau, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out.switching.numpy(), ks * sgn, rtol=0, atol=0)
    np.testing.assert_allclose(out.surface.numpy(), s, rtol=1e-15)
    # s == 0 -> no switching term at all, tau = 0 on those joints
    assert bool((out.tau[5] == 0).all()) and float(out.tau[6, 0]) == 0.0
    assert out.tau.shape == (B, N)


def test_nsmc_reference_compensation_eq20_22():
    lam = 10.0
    Kc, Ks = [1.0, 2.0, 0.5], [100.0, 50.0, 80.0]
    kc, ks = np.array(Kc), np.array(Ks)
    e, ed = random_errors(2, lam)
    rng = np.random.default_rng(3)
    q_n = rng.normal(scale=0.05, size=(B, N))
    # row 0: e + q_n and e of different signs, and the modified surface of the other sign to s
    e[0] = [0.01, -0.02, 0.03]
    ed[0] = [0.0, 0.05, -0.1]
    q_n[0] = [-0.05, 0.06, -0.08]
    s = ed + lam * e  # eq. (3), unmodified
    s_mod = ed + lam * (e + q_n)
    assert np.all(np.sign(e[0] + q_n[0]) != np.sign(e[0]))
    assert np.all(np.sign(s_mod[0]) != np.sign(s[0]))

    tau = kc * (ed + lam * (e + q_n)) + ks * np_sign(s)  # eq. (20), first line
    v = kc * s + ks * np_sign(s)  # eq. (22)

    out = NeuroSlidingModeController(lam=lam, Kc=Kc, Ks=Ks)(t(e), t(ed), t(q_n))
    np.testing.assert_allclose(out.tau.numpy(), tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.feedback.numpy(), v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.switching.numpy(), ks * np_sign(s), rtol=0, atol=0)
    np.testing.assert_allclose(out.surface.numpy(), s, rtol=1e-15)
    # v = tau - Kc lam q_n (eq. 22)
    np.testing.assert_allclose(out.feedback.numpy(), tau - kc * lam * q_n, rtol=1e-12, atol=1e-12)
    # the hand-picked row by value: sgn(s) = (+1, -1, +1), s = (0.1, -0.15, 0.2)
    np.testing.assert_allclose(out.switching[0].numpy(), [100.0, -50.0, 80.0])


def test_nsmc_with_zero_network_output_is_smc():
    e, ed = random_errors(4, 10.0)
    smc = SlidingModeController(lam=10.0, Kc=[1, 2, 3], Ks=20.0)(t(e), t(ed))
    nsmc = NeuroSlidingModeController(lam=10.0, Kc=[1, 2, 3], Ks=20.0)(t(e), t(ed), torch.zeros(B, N,
                                                                                           dtype=torch.float64))
    np.testing.assert_allclose(nsmc.tau.numpy(), smc.tau.numpy(), rtol=1e-15)


def test_network_input():
    rng = np.random.default_rng(5)
    q_d, qd_d, qdd_d, e, ed = (rng.normal(size=(B, N)) for _ in range(5))
    traj = NeuroSlidingModeController(network_inputs="trajectory")
    assert traj.input_size(N) == 9
    u = traj.network_input(t(q_d), t(qd_d), t(qdd_d), t(e), t(ed)).numpy()
    np.testing.assert_array_equal(u, np.concatenate([q_d, qd_d, qdd_d], axis=1))
    err = NeuroSlidingModeController(network_inputs="error")
    assert err.input_size(N) == 6
    u = err.network_input(t(q_d), t(qd_d), t(qdd_d), t(e), t(ed)).numpy()
    np.testing.assert_array_equal(u, np.concatenate([e, ed], axis=1))


def test_gain_errors():
    e = torch.zeros(2, N, dtype=torch.float64)
    with pytest.raises(ValueError):
        SlidingModeController(Kc=[1.0, 2.0])(e, e)
    with pytest.raises(ValueError):
        SlidingModeController(Ks=[1.0, 2.0, 3.0, 4.0])(e, e)
    # a bad value stops the construction, before any run starts
    for bad in ([1.0, -2.0, 3.0], float("nan"), "abc", [], [1.0, "x", 2.0]):
        with pytest.raises(ValueError, match="gain Kc"):
            SlidingModeController(Kc=bad)
        with pytest.raises(ValueError, match="gain Ks"):
            NeuroSlidingModeController(Ks=bad)
    for lam in (0.0, -1.0):
        with pytest.raises(ValueError):
            SlidingModeController(lam=lam)
        with pytest.raises(ValueError):
            NeuroSlidingModeController(lam=lam)


def test_call_errors():
    e = torch.zeros(2, N, dtype=torch.float64)
    with pytest.raises(ValueError):
        NeuroSlidingModeController(network_inputs="state")
    with pytest.raises(ValueError):
        SlidingModeController()(e, e, e)
    without = NeuroSlidingModeController()(e + 0.01, e - 0.02)  # no network (network=none): eq. (17)
    plain = SlidingModeController()(e + 0.01, e - 0.02)
    assert torch.equal(without.tau, plain.tau) and without.training_signal is None


# --- switching functions, PD, torque-level compensation ------------------------------------------

def test_saturation_equals_sign_outside_the_boundary_layer_and_is_linear_inside():
    from neurosmc.control import switching_function

    phi = torch.tensor([0.1, 0.2, 0.05], dtype=torch.float64)
    s = torch.linspace(-1.0, 1.0, 2001, dtype=torch.float64)[:, None].expand(-1, 3)
    sat = switching_function(s, "saturation", phi)
    outside = s.abs() >= phi
    assert torch.equal(sat[outside], torch.sign(s)[outside]) and bool(outside.any() and (~outside).any())
    torch.testing.assert_close(sat[~outside], (s / phi)[~outside])
    smooth = switching_function(s, "tanh", phi)
    assert bool((smooth.abs() <= 1).all()) and torch.equal(smooth, -switching_function(-s, "tanh", phi))
    assert torch.equal(switching_function(s, "sign", phi), torch.sign(s))


@pytest.mark.parametrize("switching", ["saturation", "tanh"])
def test_a_boundary_layer_smc_equals_sign_smc_far_from_the_surface(switching):
    e = torch.tensor([[0.5, -0.4, 0.3], [1e-4, -2e-4, 0.0]], dtype=torch.float64)
    ed = torch.zeros_like(e)
    smooth = SlidingModeController(switching=switching, boundary_layer=0.05)(e, ed)
    plain = SlidingModeController()(e, ed)
    far = (10 * e).abs() >= 0.05  # |s| = λ |e| here
    if switching == "saturation":
        assert torch.equal(smooth.tau[far], plain.tau[far])
    else:
        torch.testing.assert_close(smooth.tau[far], plain.tau[far], rtol=1e-12, atol=1e-12)
    near = ~far & (e != 0)
    assert bool(near.any()) and bool((smooth.switching[near].abs() < 100).all())  # inside: less than Ks


def test_pd_law_and_its_surface():
    from neurosmc.control import PDController

    e = torch.tensor([[0.1, -0.2, 0.3]], dtype=torch.float64)
    ed = torch.tensor([[1.0, 0.5, -2.0]], dtype=torch.float64)
    out = PDController(Kp=[100.0, 200.0, 300.0], Kd=[10.0, 20.0, 50.0])(e, ed)
    kp, kd = torch.tensor([100.0, 200.0, 300.0]), torch.tensor([10.0, 20.0, 50.0])
    torch.testing.assert_close(out.tau, kp * e + kd * ed)
    torch.testing.assert_close(out.tau, kd * out.surface)  # τ = Kd s, s = ė + Kp/Kd e
    assert torch.equal(out.switching, torch.zeros_like(e))
    with pytest.raises(ValueError, match="Kd"):
        PDController(Kd=0.0)


def test_torque_level_compensation_adds_q_n_to_the_torque_and_learns_from_v():
    from neurosmc.control import TorqueCompensationController

    e = torch.tensor([[0.01, -0.02, 0.005]], dtype=torch.float64)
    ed = torch.tensor([[0.1, 0.05, -0.2]], dtype=torch.float64)
    q_n = torch.tensor([[3.0, -1.0, 0.5]], dtype=torch.float64)
    out = TorqueCompensationController(Kc=2.0)(e, ed, q_n)
    plain = SlidingModeController(Kc=2.0)(e, ed)
    torch.testing.assert_close(out.tau, plain.tau + q_n)
    torch.testing.assert_close(out.training_signal, plain.feedback)
    assert torch.equal(out.compensation_gain, torch.ones_like(e))
    assert torch.equal(TorqueCompensationController(Kc=2.0)(e, ed).tau, plain.tau)  # no network: eq. (17)
