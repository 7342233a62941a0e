"""The RBF-like network (paper eqs. 6-7) against numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from neurosmc.networks import RBFLikeNetwork, rbf_like_activation
from neurosmc.networks.stacked import stacked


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
    net = stacked(RBFLikeNetwork, [3, 4, 5], n_inputs=9, n_outputs=3, hidden_units=6)
    u = torch.randn(3, 9, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 5
    out = net(u)
    assert out.shape == (3, 3)
    assert bool((out == 0).all())
    assert net.weight.shape == (3, 6, 3) and net.bias.shape == (3, 3)
    assert net.input_weight.shape == (3, 6, 9) and net.input_offset.shape == (3, 6)
    assert net.per_seed("hidden", u).shape == (3, 6)
    one = stacked(RBFLikeNetwork, [0], n_inputs=2, n_outputs=5, hidden_units=4)
    assert one(torch.zeros(1, 2, dtype=torch.float64)).shape == (1, 5)


def test_identical_map_makes_all_hidden_units_equal():
    net = stacked(RBFLikeNetwork, [0, 1], n_inputs=4, n_outputs=3, hidden_units=6, hidden_map="identical")
    rng = np.random.default_rng(1)
    for _ in range(3):
        u = rng.normal(size=(2, 4)) * 2
        psi = net.per_seed("hidden", torch.tensor(u)).numpy()
        # every unit is psi(sum of the inputs): Fig. 1 read literally
        np.testing.assert_allclose(psi, np.repeat(np_psi(u.sum(-1))[:, None], 6, axis=1), rtol=1e-12, atol=1e-15)


def test_offset_map_buffers():
    net = stacked(RBFLikeNetwork, [0, 1, 2], n_inputs=5, n_outputs=3, hidden_units=5, hidden_map="offset")
    np.testing.assert_allclose(net.input_offset.numpy(), np.tile([-2.0, -1.0, 0.0, 1.0, 2.0], (3, 1)), atol=1e-15)
    assert bool((net.input_weight == 1).all())
    u = np.array([[0.1, 0.2, -0.3, 0.0, 0.4]] * 3)
    psi = net.per_seed("hidden", torch.tensor(u)).numpy()
    np.testing.assert_allclose(psi[0], np_psi(0.4 + np.array([-2.0, -1.0, 0.0, 1.0, 2.0])), rtol=1e-12)
    # distinct offsets -> distinct units
    assert len(np.unique(np.round(psi[0], 12))) == 5


def test_random_map_depends_on_own_seed_only():
    seeds = [11, 22, 33]
    net = stacked(RBFLikeNetwork, seeds, n_inputs=9, n_outputs=3, hidden_units=6, hidden_map="random")
    for b, seed in enumerate(seeds):
        one = stacked(RBFLikeNetwork, [seed], n_inputs=9, n_outputs=3, hidden_units=6, hidden_map="random")
        assert torch.equal(net.input_weight[b], one.input_weight[0])
        assert torch.equal(net.input_offset[b], one.input_offset[0])
    # a different batch composition does not change seed 22's map
    other = stacked(RBFLikeNetwork, [99, 22], n_inputs=9, n_outputs=3, hidden_units=6)
    assert torch.equal(other.input_weight[1], net.input_weight[1])
    # different seeds differ
    assert not torch.equal(net.input_weight[0], net.input_weight[1])
    assert not torch.equal(net.input_offset[1], net.input_offset[2])
    # hidden units are not all identical
    u = torch.randn(3, 9, dtype=torch.float64, generator=torch.Generator().manual_seed(5))
    psi = net.per_seed("hidden", u).numpy()
    assert np.all(psi.std(axis=1) > 1e-3)


def test_forward_matches_numpy_with_given_weights():
    B, I, H, K = 2, 4, 6, 3
    net = stacked(RBFLikeNetwork, [7, 8], n_inputs=I, n_outputs=K, hidden_units=H)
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
    net = stacked(RBFLikeNetwork, [0, 1], n_inputs=3, n_outputs=2, dtype=torch.float32)
    assert net.weight.dtype == torch.float32 and net.input_weight.dtype == torch.float32
    assert net(torch.zeros(2, 3)).dtype == torch.float32


@pytest.mark.parametrize("kwargs", [{"hidden_map": "gaussian"}, {"hidden_map": ""}, {"hidden_units": 0},
                                    {"hidden_units": -3}])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        stacked(RBFLikeNetwork, [0], n_inputs=3, n_outputs=3, **kwargs)


# --- the other architectures: Gaussian RBF, MLP -------------------------------------------------

from neurosmc.networks import GaussianRBFNetwork, MLPNetwork, input_scaling, learned_parameters  # noqa: E402

RANGE = torch.tensor([[-2.0, 0.0, 5.0], [2.0, 1.0, 5.0]])  # the last input has no range: ±1 kept

ARCHITECTURES = {
    "gaussian": lambda seeds, **kw: stacked(GaussianRBFNetwork, seeds, 3, 2, hidden_units=7, input_range=RANGE, **kw),
    "gaussian_learned": lambda seeds, **kw: stacked(GaussianRBFNetwork, seeds, 3, 2, hidden_units=7, learn_centres=True,
                                                               input_range=RANGE, **kw),
    "mlp": lambda seeds, **kw: stacked(MLPNetwork, seeds, 3, 2, hidden=[5, 4], input_range=RANGE, **kw),
    "mlp_relu": lambda seeds, **kw: stacked(MLPNetwork, seeds, 3, 2, hidden=[6], activation="relu", **kw),
}


def test_input_scaling_maps_the_range_to_plus_minus_one():
    centre, half = input_scaling(RANGE, 3)
    assert centre.shape == half.shape == (3,)
    z = (RANGE.double() - centre) / half
    torch.testing.assert_close(z[:, :2], torch.tensor([[-1.0, -1.0], [1.0, 1.0]], dtype=torch.float64))
    assert half[2] == 1.0 and centre[2] == 5.0
    with pytest.raises(ValueError, match="input_range must be"):
        input_scaling(torch.zeros(3, 3), 3)


@pytest.mark.parametrize("name", sorted(ARCHITECTURES))
def test_architectures_start_at_zero_and_depend_on_their_own_seed_only(name):
    build = ARCHITECTURES[name]
    u = torch.randn(2, 3, dtype=torch.float64)
    pair, alone = build([4, 9]), build([9])
    assert torch.equal(pair(u), torch.zeros(2, 2, dtype=torch.float64))  # q_n(0) = 0
    for (key, a), (_, b) in zip([*pair.named_parameters(), *pair.named_buffers()],
                                [*alone.named_parameters(), *alone.named_buffers()], strict=True):
        assert torch.equal(a[1], b[0]), key  # seed 9's network whatever else is in the batch
    drawn = pair.state_dict()["centres" if name.startswith("gaussian") else "weight1"]
    assert not torch.equal(drawn[0], drawn[1])  # the seeds draw different networks


def test_learned_parameter_counts():
    assert learned_parameters(ARCHITECTURES["gaussian"]([0])) == 7 * 2 + 2  # the output layer
    assert learned_parameters(ARCHITECTURES["gaussian_learned"]([0])) == 7 * 2 + 2 + 7 * 3 + 7  # + centres, widths
    assert learned_parameters(ARCHITECTURES["mlp"]([0])) == (3 * 5 + 5) + (5 * 4 + 4) + (4 * 2 + 2)
    assert learned_parameters(stacked(RBFLikeNetwork, [0, 1], 9, 3)) == 6 * 3 + 3  # the paper's 21
    assert learned_parameters(None) == 0


def test_gaussian_units_are_the_formula():
    net = stacked(GaussianRBFNetwork, [0], 3, 2, hidden_units=4, width=0.7, input_range=RANGE)
    u = torch.tensor([[1.0, 0.25, 5.5]], dtype=torch.float64)
    z = torch.tensor([0.5, -0.5, 0.5], dtype=torch.float64)
    sigma = 0.7 * math.sqrt(3) / 2
    expected = torch.exp(-((z - net.centres[0]) ** 2).sum(-1) / (2 * sigma**2))
    torch.testing.assert_close(net.per_seed("hidden", u)[0], expected)
    assert (net.centres.abs() <= 1).all() and "centres" in dict(net.named_buffers())


def test_mlp_hidden_weights_scale_with_fan_in_and_every_layer_learns():
    net = stacked(MLPNetwork, list(range(200)), 50, 3, hidden=[40], init_scale=2.0)
    assert float(net.weight1.detach().std()) == pytest.approx(2.0 / math.sqrt(50), rel=0.05)
    assert {k for k, _ in net.named_parameters()} == {"weight1", "bias1", "weight_out", "bias_out"}


@pytest.mark.parametrize("kwargs, message", [({"hidden": [4, 4, 4]}, "one or two"), ({"hidden": [0]}, "one or two"),
                                             ({"activation": "gelu"}, "activation"),
                                             ({"init_scale": -1}, "init_scale")])
def test_mlp_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        stacked(MLPNetwork, [0], 3, 2, **kwargs)


@pytest.mark.parametrize("kwargs, message", [({"hidden_units": 0}, "hidden_units"), ({"width": 0.0}, "width")])
def test_gaussian_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        stacked(GaussianRBFNetwork, [0], 3, 2, **kwargs)
