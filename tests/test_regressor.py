"""The regressor of a serial chain (neurosmc.robot.regressor) against Pinocchio's joint-torque
regressor (its Newton–Euler C, polarised here into the Christoffel one), on the paper's arm and the
Panda at random states: the same matrix, θ Pinocchio's dynamic parameters, Y θ = M a + C v + G, and
Ṁ − 2C skew-symmetric with Ṁ by central differences of Pinocchio's M along q̇."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import oracle
from numpy_loop import pinocchio_model

from neurosmc.robot import RigidBodyRobot, asset_path, unrolled
from neurosmc.robot.regressor import inertial_parameters, regressor

pin = oracle("pinocchio")
PANDA = "example-robot-data:panda_description/urdf/panda.urdf"
ARMS = {"paper": lambda: RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf")),
        "panda": lambda: RigidBodyRobot.from_urdf(PANDA, end_effector="panda_hand_tcp",
                                                  locked_joints=("panda_finger_joint1", "panda_finger_joint2"))}
# ours (m, mc, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz) from Pinocchio's (m, mc, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)
ORDER = [0, 1, 2, 3, 4, 5, 7, 6, 8, 9]


def _pinocchio(arm_name: str, arm: RigidBodyRobot):
    if arm_name == "paper":
        return pinocchio_model(asset_path("three_link_rods.urdf"))
    full = pin.buildModelFromUrdf(str(arm.urdf_path))  # the Panda, its fingers locked as ours are
    fingers = [full.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, fingers, pin.neutral(full))
    return model, model.createData()


def _states(n: int, count: int = 3, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [tuple(rng.standard_normal(n) for _ in range(4)) for _ in range(count)]


@pytest.fixture(scope="module", params=list(ARMS))
def arm_and_oracle(request):
    arm = ARMS[request.param]()
    return arm, _pinocchio(request.param, arm)


def test_the_regressor_is_pinocchios_polarised_into_the_christoffel_c(arm_and_oracle):
    arm, (model, data) = arm_and_oracle
    n = arm.n_joints
    columns = [10 * body + k for body in range(n) for k in ORDER]
    theta = np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])
    torch.testing.assert_close(inertial_parameters(arm.model), torch.tensor(theta[columns]), rtol=1e-12, atol=1e-12)
    for q, qd, v, a in _states(n):
        def newton_euler(w, acc, q=q):
            return pin.computeJointTorqueRegressor(model, data, q, w, acc).copy()

        still = np.zeros(n)
        expected = newton_euler(still, a) + (newton_euler(qd + v, still) - newton_euler(qd - v, still)) / 4
        ours = regressor(arm.model, *(torch.tensor(x)[None] for x in (q, qd, v, a)))[0].numpy()
        assert np.abs(ours - expected[:, columns]).max() <= 1e-12 * max(1.0, np.abs(expected).max())


def test_y_theta_is_the_dynamics_and_m_dot_minus_2c_is_skew(arm_and_oracle):
    arm, (model, data) = arm_and_oracle
    n = arm.n_joints
    theta = inertial_parameters(arm.model)
    for q, qd, v, a in _states(n, seed=1):
        q_, qd_, v_, a_ = (torch.tensor(x)[None] for x in (q, qd, v, a))
        y = regressor(arm.model, q_, qd_, v_, a_)[0]
        mass = unrolled.mass_matrix(arm.model, q_)[0]
        gravity = unrolled.bias_forces(arm.model, q_, torch.zeros_like(q_))[0]
        coriolis = torch.stack([regressor(arm.model, q_, qd_, torch.eye(n, dtype=torch.float64)[j][None],
                                          torch.zeros_like(q_))[0] @ theta - gravity for j in range(n)], -1)
        torch.testing.assert_close(y @ theta, mass @ a_[0] + coriolis @ v_[0] + gravity, rtol=1e-12, atol=1e-10)
        # C q̇ as Pinocchio's Newton–Euler gives it (every convention agrees on C(q, q̇) q̇)
        rnea = pin.rnea(model, data, q, qd, np.zeros(n)) - pin.computeGeneralizedGravity(model, data, q)
        torch.testing.assert_close(coriolis @ qd_[0], torch.tensor(rnea), rtol=1e-10, atol=1e-10)
        h = 1e-6
        m_dot = (_mass(model, data, q + h * qd) - _mass(model, data, q - h * qd)) / (2 * h)
        skew = m_dot - 2 * coriolis.numpy()
        assert np.abs(skew + skew.T).max() < 1e-6 * max(1.0, np.abs(m_dot).max())


def _mass(model, data, q):
    mass = pin.crba(model, data, q).copy()
    return np.triu(mass) + np.triu(mass, 1).T
