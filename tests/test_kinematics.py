"""End-effector kinematics: the paper's start pose, pytorch-kinematics vs the dynamics' own FK,
and the geometric Jacobian against finite differences (linear rows) and Pinocchio (angular rows).

Shapes: q (B, n); positions (B, 3); Jacobian (B, 6, n) with the linear rows first.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from conftest import PAPER_Q0, batch_sizes, oracle, robots


def _configurations(n: int, batch: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(batch, n, generator=g, dtype=torch.float64) * 2 - 1) * math.pi  # (B, n)


def test_paper_start_pose_reaches_the_circle(paper_arm):
    """FK(q0) is the start of eq. (40), x_d(0), to 1 mm (q0 is printed with 4 decimals)."""
    q0 = torch.tensor([PAPER_Q0], dtype=torch.float64)
    x0 = paper_arm.end_effector_position(q0)[0]
    c = math.cos(-math.pi / 4) * 0.2
    s = math.sin(-math.pi / 4) * 0.2
    x_d0 = torch.tensor([0.408 + c, 0.408, 0.66 - s], dtype=torch.float64)
    gap = (x0 - x_d0).norm().item()
    assert gap < 1e-3, f"FK(q0) = {x0.tolist()} is {gap * 1e3:.3f} mm from x_d(0) = {x_d0.tolist()}"


@robots
@batch_sizes
def test_pytorch_kinematics_matches_dynamics_fk(robot, batch):
    q = _configurations(robot.n_joints, batch, seed=batch)
    pk_fk = robot.end_effector_position(q)
    own_fk = robot.body_end_effector_position(q)
    assert pk_fk.shape == own_fk.shape == (batch, 3)
    assert pk_fk.dtype == own_fk.dtype == torch.float64
    assert batch == 1 or (pk_fk.std(0) > 1e-3).all()  # configurations spread out: a real comparison
    torch.testing.assert_close(pk_fk, own_fk, rtol=0, atol=1e-12)


@robots
@batch_sizes
def test_jacobian_linear_rows_match_finite_differences(robot, batch):
    n = robot.n_joints
    q = _configurations(n, batch, seed=100 + batch)
    jac = robot.jacobian(q)
    assert jac.shape == (batch, 6, n)
    h = 1e-6
    eye = torch.eye(n, dtype=torch.float64)
    columns = [
        (robot.end_effector_position(q + h * eye[j]) - robot.end_effector_position(q - h * eye[j])) / (2 * h)
        for j in range(n)
    ]
    fd = torch.stack(columns, dim=-1)  # (B, 3, n)
    # central differences: O(h²) truncation ≈ 1e-12, round-off ≈ 1e-16 / h = 1e-10
    torch.testing.assert_close(jac[:, :3], fd, rtol=0, atol=1e-8)


@robots
def test_jacobian_angular_rows_match_pinocchio(robot):
    """Angular rows: the joint axes in the world frame. Pinocchio's frame Jacobian with
    LOCAL_WORLD_ALIGNED is the same object (world axes, reference point at the tool frame)."""
    pin = oracle("pinocchio")
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = model.createData()
    frame = model.getFrameId(robot.model.end_effector, pin.FrameType.BODY)
    q = _configurations(robot.n_joints, 3, seed=7)
    jac = robot.jacobian(q).numpy()
    for b in range(q.shape[0]):
        ref = pin.computeFrameJacobian(model, data, q[b].numpy(), frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jac[b], ref, rtol=0, atol=1e-10, err_msg=f"seed {b}")
