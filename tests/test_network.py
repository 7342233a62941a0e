"""The RBF-like network (paper eqs. 6-7) against numpy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neurosmc.networks import RBFLikeNetwork, rbf_like_activation


def np_psi(x: np.ndarray) -> np.ndarray:
    """Eq. (6) written literally: (1 - e^{-x}) / (1 + e^{-x})."""
    return (1.0 - np.exp(-x)) / (1.0 + np.exp(-x))


def test_activation_matches_eq6_for_moderate_inputs():
    x = np.linspace(-30.0, 30.0, 241)
    got = rbf_like_activation(torch.tensor(x, dtype=torch.float64)).numpy()
    np.testing.assert_allclose(got, np_psi(x), rtol=1e-12, atol=1e-15)
    # a few values by hand: psi(0) = 0, psi(ln 3) = (1 - 1/3) / (1 + 1/3) = 1/2, odd function
    hand = rbf_like_activation(torch.tensor([0.0, np.log(3.0), -np.log(3.0)], dtype=torch.float64)).numpy()
    np.testing.assert_allclose(hand, [0.0, 0.5, -0.5], atol=1e-15)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_activation_is_overflow_safe(dtype):
    big = 1e300 if dtype == torch.float64 else 1e30
    x = torch.tensor([1e4, -1e4, big, -big], dtype=dtype)
    y = rbf_like_activation(x)
    assert bool(torch.isfinite(y).all())
    assert bool((y.abs() <= 1.0).all())
    np.testing.assert_allclose(y.double().numpy(), [1.0, -1.0, 1.0, -1.0], atol=1e-12)


def test_output_is_zero_at_initialisation_and_has_shape_b_k():
    net = RBFLikeNetwork([3, 4, 5], n_inputs=9, n_outputs=3, hidden_units=6)
    u = torch.randn(3, 9, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 5
    out = net(u)
    assert out.shape == (3, 3)
    assert bool((out == 0).all())
    assert net.weight.shape == (3, 6, 3) and net.bias.shape == (3, 3)
    assert net.input_weight.shape == (3, 6, 9) and net.input_offset.shape == (3, 6)
    assert net.hidden(u).shape == (3, 6)
    assert RBFLikeNetwork([0], n_inputs=2, n_outputs=5, hidden_units=4)(torch.zeros(1, 2, dtype=torch.float64)).shape \
        == (1, 5)


def test_identical_map_makes_all_hidden_units_equal():
    net = RBFLikeNetwork([0, 1], n_inputs=4, n_outputs=3, hidden_units=6, hidden_map="identical")
    rng = np.random.default_rng(1)
    for _ in range(3):
        u = rng.normal(size=(2, 4)) * 2
        psi = net.hidden(torch.tensor(u)).numpy()
        # every unit is psi(sum of the inputs): Fig. 1 read literally
        np.testing.assert_allclose(psi, np.repeat(np_psi(u.sum(-1))[:, None], 6, axis=1), rtol=1e-12, atol=1e-15)


def test_offset_map_buffers():
    net = RBFLikeNetwork([0, 1, 2], n_inputs=5, n_outputs=3, hidden_units=5, hidden_map="offset")
    np.testing.assert_allclose(net.input_offset.numpy(), np.tile([-2.0, -1.0, 0.0, 1.0, 2.0], (3, 1)), atol=1e-15)
    assert bool((net.input_weight == 1).all())
    u = np.array([[0.1, 0.2, -0.3, 0.0, 0.4]] * 3)
    psi = net.hidden(torch.tensor(u)).numpy()
    np.testing.assert_allclose(psi[0], np_psi(0.4 + np.array([-2.0, -1.0, 0.0, 1.0, 2.0])), rtol=1e-12)
    # distinct offsets -> distinct units
    assert len(np.unique(np.round(psi[0], 12))) == 5


def test_random_map_depends_on_own_seed_only():
    seeds = [11, 22, 33]
    net = RBFLikeNetwork(seeds, n_inputs=9, n_outputs=3, hidden_units=6, hidden_map="random")
    for b, seed in enumerate(seeds):
        one = RBFLikeNetwork([seed], n_inputs=9, n_outputs=3, hidden_units=6, hidden_map="random")
        assert torch.equal(net.input_weight[b], one.input_weight[0])
        assert torch.equal(net.input_offset[b], one.input_offset[0])
    # a different batch composition does not change seed 22's map
    other = RBFLikeNetwork([99, 22], n_inputs=9, n_outputs=3, hidden_units=6)
    assert torch.equal(other.input_weight[1], net.input_weight[1])
    # different seeds differ
    assert not torch.equal(net.input_weight[0], net.input_weight[1])
    assert not torch.equal(net.input_offset[1], net.input_offset[2])
    # hidden units are not all identical
    u = torch.randn(3, 9, dtype=torch.float64, generator=torch.Generator().manual_seed(5))
    psi = net.hidden(u).numpy()
    assert np.all(psi.std(axis=1) > 1e-3)


def test_forward_matches_numpy_with_given_weights():
    B, I, H, K = 2, 4, 6, 3
    net = RBFLikeNetwork([7, 8], n_inputs=I, n_outputs=K, hidden_units=H)
    rng = np.random.default_rng(2)
    w = rng.normal(size=(B, H, K))
    bias = rng.normal(size=(B, K))
    with torch.no_grad():
        net.weight.copy_(torch.tensor(w))
        net.bias.copy_(torch.tensor(bias))
    V = net.input_weight.numpy().copy()
    c = net.input_offset.numpy().copy()
    u = rng.normal(size=(B, I))
    expected = np.empty((B, K))
    for b in range(B):
        psi = np_psi(V[b] @ u[b] + c[b])  # (H,)
        for k in range(K):
            expected[b, k] = sum(psi[j] * w[b, j, k] for j in range(H)) + bias[b, k]  # eq. (7)
    got = net(torch.tensor(u)).detach().numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)


def test_float32_parameters():
    net = RBFLikeNetwork([0, 1], n_inputs=3, n_outputs=2, dtype=torch.float32)
    assert net.weight.dtype == torch.float32 and net.input_weight.dtype == torch.float32
    assert net(torch.zeros(2, 3)).dtype == torch.float32


@pytest.mark.parametrize("kwargs", [{"hidden_map": "gaussian"}, {"hidden_map": ""}, {"hidden_units": 0},
                                    {"hidden_units": -3}])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        RBFLikeNetwork([0], n_inputs=3, n_outputs=3, **kwargs)
