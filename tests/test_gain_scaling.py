"""gain_scaling (neurosmc.control.gain_scaling): every torque gain of a controller shaped per joint
by its effective inertia 1 / (M(q0)⁻¹)_ii, or by M_ii(q0), over the largest, M from Pinocchio on the
same URDF; every controller option declares gains its constructor takes; grids and refusals."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, oracle
from hydra.utils import get_object
from omegaconf import OmegaConf

from neurosmc.control import gain_scaling
from neurosmc.robot import asset_path
from neurosmc.run.config import ConfigError, from_overrides

pin = oracle("pinocchio")
CONTROLLERS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "configs" / "controller").glob("*.yaml"))


def _weights_by_pinocchio(scaling: str = "effective_inertia") -> np.ndarray:
    model = pin.buildModelFromUrdf(str(asset_path("three_link_rods.urdf")))
    mass = pin.crba(model, model.createData(), np.asarray(PAPER_Q0, dtype=float))
    mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle only
    # each joint's inertia with the others free, or with them held
    inertia = 1.0 / np.diag(np.linalg.inv(mass)) if scaling == "effective_inertia" else np.diag(mass)
    return inertia / inertia.max()


def _target(name: str):
    return get_object(OmegaConf.load(Path(__file__).resolve().parents[1] / "configs" / "controller"
                                      / f"{name}.yaml")._target_)


def test_every_joint_gets_the_same_gain_per_unit_of_inertia_the_heaviest_the_gain_given():
    spec = from_overrides(["controller=smc", "gain_scaling=effective_inertia", "controller.Ks=50", "controller.Kc=2",
                           "debug=fast"])
    w = _weights_by_pinocchio()
    assert w.max() == 1.0 and w.min() < 0.5  # the paper's arm: joints of different inertia
    np.testing.assert_allclose(np.asarray(spec.controller.Ks, dtype=float), 50 * w, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(spec.controller.Kc, dtype=float), 2 * w, rtol=1e-12)
    plain = from_overrides(["controller=smc", "controller.Ks=50", "debug=fast"])
    assert plain.controller.Ks == 50  # off by default: the gains as given


def test_inertia_scaling_uses_the_mass_matrix_diagonal():
    spec = from_overrides(["controller=smc", "gain_scaling=inertia", "controller.Ks=50", "debug=fast"])
    w = _weights_by_pinocchio("inertia")
    assert np.abs(w - _weights_by_pinocchio()).max() > 0.1  # the two scalings differ on the paper's arm
    np.testing.assert_allclose(np.asarray(spec.controller.Ks, dtype=float), 50 * w, rtol=1e-12)


def test_a_gain_given_per_joint_is_shaped_joint_by_joint():
    spec = from_overrides(["controller=smc", "gain_scaling=effective_inertia", "controller.Ks=[10,20,30]",
                           "debug=fast"])
    np.testing.assert_allclose(np.asarray(spec.controller.Ks, dtype=float),
                               np.array([10, 20, 30]) * _weights_by_pinocchio(), rtol=1e-12)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_scales_what_it_declares_or_says_why_not(name):
    target = _target(name)
    declared = getattr(target, "INERTIA_GAINS", ())
    overrides = [f"controller={name}", "gain_scaling=effective_inertia", "debug=fast", "network=rbf_like"]
    if name == "super_twisting":  # its gain condition on the stated bound would refuse the light joint's k2
        overrides.append("controller.perturbation_rate=0")
    if not declared:
        with pytest.raises(ConfigError, match=f"gain scaling does not apply to {target.__name__}: "):
            from_overrides(overrides)
        return
    parameters = inspect.signature(target).parameters
    assert set(declared) <= set(parameters), f"{target.__name__} declares gains its constructor does not take"
    plain = from_overrides(overrides[:1] + overrides[2:]).controller
    scaled = from_overrides(overrides).controller
    w = _weights_by_pinocchio()
    for gain in declared:
        given = np.broadcast_to(np.asarray(getattr(plain, gain), dtype=float), (3,))
        np.testing.assert_allclose(np.asarray(getattr(scaled, gain), dtype=float), given * w, rtol=1e-12,
                                   err_msg=f"{name}.{gain}")


def test_a_grid_of_gains_becomes_one_gain_per_seed_and_joint():
    spec = from_overrides(["controller=smc", "gain_scaling=effective_inertia", "grid={controller.Ks: [10, 100]}",
                           "sim.num_seeds=2", "debug=fast"])
    cells = spec.controller.Ks
    assert isinstance(cells, torch.Tensor) and cells.shape == (4, 3)
    w = torch.as_tensor(_weights_by_pinocchio())
    expected = torch.stack([10 * w, 10 * w, 100 * w, 100 * w])
    torch.testing.assert_close(cells.to(torch.float64).sort(dim=0).values, expected.sort(dim=0).values,
                               rtol=1e-12, atol=0)


def test_bad_scalings_are_one_line_errors():
    with pytest.raises(ConfigError, match="gain_scaling must be one of none, inertia, effective_inertia, got 'mass'"):
        from_overrides(["gain_scaling=mass"])

    class UsersLaw:
        def __init__(self, K: float = 1.0):
            self.K = K

    with pytest.raises(ValueError, match="does not apply to UsersLaw: it declares no INERTIA_GAINS"):
        gain_scaling.scaled_gains(UsersLaw, {}, torch.ones(3))
    UsersLaw.INERTIA_GAINS = ("K",)
    with pytest.raises(ValueError, match="gain K has 2 entries, the arm has 3 joints"):
        gain_scaling.scaled_gains(UsersLaw, {"K": [1.0, 2.0]}, torch.ones(3))
