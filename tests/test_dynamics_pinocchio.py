"""Batched torch rigid-body dynamics checked against Pinocchio.

Pinocchio is the independent oracle here: it reads the same URDF with its own
parser and computes the joint-space quantities with its own algorithms (CRBA,
RNEA, ABA, forward kinematics). Every batch element of our batched
``RigidBodyRobot`` is compared with Pinocchio evaluated one configuration at a
time, for two robots:

* ``three_link_rods.urdf``: the paper's planar arm (shipped with the package);
* ``tests/assets/seven_dof_arm.urdf``: a general 7-DOF arm with rotated joint
  origins, unaligned joint axes, a tilted base, offset and rotated centres of
  mass, full inertia tensors and fixed links both mid-chain and at the tip.

Gravity is 9.81 m/s^2 along -z in both (Pinocchio's default ``model.gravity``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import oracle

pin = oracle("pinocchio")

import torch  # noqa: E402

from neurosmc.robot import RigidBodyRobot, asset_path  # noqa: E402

SEVEN_DOF_URDF = Path(__file__).resolve().parent / "assets" / "seven_dof_arm.urdf"

ROBOTS = ("three_link_rods", "seven_dof_arm")
BATCH_SIZES = (1, 3, 7)

# float64 must agree with Pinocchio to round-off. The relative term is tiny and only
# matters for forward dynamics, whose entries can reach a few hundred rad/s^2.
ATOL64 = 1e-9
RTOL64 = 1e-10
# float32 only has to agree loosely.
ATOL32 = 1e-3
RTOL32 = 1e-3

SEED = 20240611


def _urdf_path(name: str) -> Path:
    if name == "three_link_rods":
        return Path(asset_path("three_link_rods.urdf"))
    if name == "seven_dof_arm":
        return SEVEN_DOF_URDF
    raise KeyError(name)


@cache
def _tip_link(name: str) -> str:
    """The last link of the (serial) chain: the only child link that is nobody's parent."""
    root = ET.parse(_urdf_path(name)).getroot()
    parents = {j.find("parent").get("link") for j in root.iter("joint")}
    children = [j.find("child").get("link") for j in root.iter("joint")]
    leaves = [c for c in children if c not in parents]
    assert len(leaves) == 1, f"{name}: expected a serial chain with one tip link, got {leaves}"
    return leaves[0]


@cache
def _pin_model(name: str):
    model = pin.buildModelFromUrdf(str(_urdf_path(name)))
    ee = _tip_link(name)
    assert model.existFrame(ee), f"{name}: Pinocchio has no frame {ee!r}"
    return model, model.getFrameId(ee, pin.FrameType.BODY)


@cache
def _robot(name: str, dtype: torch.dtype, default_ee: bool = False) -> RigidBodyRobot:
    kwargs = {} if default_ee else {"end_effector": _tip_link(name)}
    return RigidBodyRobot.from_urdf(_urdf_path(name), dtype=dtype, device="cpu", **kwargs)


def _samples(name: str, batch: int):
    """q ~ U[-pi, pi], qd, qdd, tau ~ N(0, 2), from a generator fixed per (robot, batch)."""
    n = _pin_model(name)[0].nq
    rng = np.random.default_rng([SEED, ROBOTS.index(name), batch])
    q = rng.uniform(-np.pi, np.pi, size=(batch, n))
    qd = rng.normal(0.0, 2.0, size=(batch, n))
    qdd = rng.normal(0.0, 2.0, size=(batch, n))
    tau = rng.normal(0.0, 2.0, size=(batch, n))
    return q, qd, qdd, tau


def _oracle(name: str, q, qd, qdd, tau) -> dict[str, np.ndarray]:
    """Pinocchio, one batch element at a time."""
    model, ee_id = _pin_model(name)
    data = model.createData()
    out = {k: [] for k in ("M", "bias", "gravity", "id", "fd", "ee")}
    for qi, qdi, qddi, taui in zip(q, qd, qdd, tau, strict=False):
        M = pin.crba(model, data, qi).copy()
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle only
        out["M"].append(M)
        out["bias"].append(pin.nonLinearEffects(model, data, qi, qdi).copy())
        out["gravity"].append(pin.computeGeneralizedGravity(model, data, qi).copy())
        out["id"].append(pin.rnea(model, data, qi, qdi, qddi).copy())
        out["fd"].append(pin.aba(model, data, qi, qdi, taui).copy())
        pin.framesForwardKinematics(model, data, qi)
        out["ee"].append(data.oMf[ee_id].translation.copy())
    res = {k: np.stack(v) for k, v in out.items()}
    for k, v in res.items():
        assert np.all(np.isfinite(v)), f"{name}: Pinocchio returned non-finite {k}"
    return res


def _t(x: np.ndarray, dtype=torch.float64) -> torch.Tensor:
    return torch.as_tensor(x, dtype=dtype)


def _np(x: torch.Tensor) -> np.ndarray:
    return x.detach().cpu().to(torch.float64).numpy()


def _assert_each(name, what, ours, ref, rtol=RTOL64, atol=ATOL64):
    assert ours.shape == ref.shape, f"{name} {what}: shape {ours.shape} != {ref.shape}"
    for b in range(ref.shape[0]):
        np.testing.assert_allclose(
            ours[b], ref[b], rtol=rtol, atol=atol,
            err_msg=f"{name}: {what} differs from Pinocchio at batch element {b}",
        )


robot_names = pytest.mark.parametrize("name", ROBOTS)
batch_sizes = pytest.mark.parametrize("batch", BATCH_SIZES)


@robot_names
def test_models_agree_on_structure(name):
    model, _ = _pin_model(name)
    robot = _robot(name, torch.float64)
    assert robot.n_joints == model.nq == model.nv, (robot.n_joints, model.nq, model.nv)
    if name == "seven_dof_arm":
        assert model.nq == 7
    np.testing.assert_allclose(model.gravity.linear, [0.0, 0.0, -9.81], atol=0, rtol=0)


@robot_names
@batch_sizes
def test_output_shapes_and_dtype(name, batch):
    robot = _robot(name, torch.float64)
    n = robot.n_joints
    q, qd, qdd, tau = (_t(x) for x in _samples(name, batch))
    outputs = {
        "mass_matrix": (robot.mass_matrix(q), (batch, n, n)),
        "bias_forces": (robot.bias_forces(q, qd), (batch, n)),
        "gravity": (robot.gravity(q), (batch, n)),
        "inverse_dynamics": (robot.inverse_dynamics(q, qd, qdd), (batch, n)),
        "forward_dynamics": (robot.forward_dynamics(q, qd, tau), (batch, n)),
        "end_effector_position": (robot.end_effector_position(q), (batch, 3)),
    }
    for what, (value, shape) in outputs.items():
        assert tuple(value.shape) == shape, f"{name} {what}: shape {tuple(value.shape)} != {shape}"
        assert value.dtype == torch.float64, f"{name} {what}: dtype {value.dtype}"
        assert torch.isfinite(value).all(), f"{name} {what}: non-finite values"


@robot_names
@batch_sizes
def test_mass_matrix(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).mass_matrix(_t(q)))
    _assert_each(name, "mass matrix", ours, ref["M"])


@robot_names
@batch_sizes
def test_bias_forces(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).bias_forces(_t(q), _t(qd)))
    _assert_each(name, "bias forces C(q,qd)qd + G(q)", ours, ref["bias"])


@robot_names
@batch_sizes
def test_gravity(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).gravity(_t(q)))
    _assert_each(name, "gravity torque G(q)", ours, ref["gravity"])


@robot_names
@batch_sizes
def test_inverse_dynamics(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).inverse_dynamics(_t(q), _t(qd), _t(qdd)))
    _assert_each(name, "inverse dynamics", ours, ref["id"])


@robot_names
@batch_sizes
def test_forward_dynamics(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).forward_dynamics(_t(q), _t(qd), _t(tau)))
    _assert_each(name, "forward dynamics", ours, ref["fd"])


@robot_names
@batch_sizes
def test_end_effector_position(name, batch):
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64).end_effector_position(_t(q)))
    _assert_each(name, f"end-effector ({_tip_link(name)}) position", ours, ref["ee"])


@robot_names
def test_default_end_effector_is_tip_link(name):
    q, qd, qdd, tau = _samples(name, 3)
    ref = _oracle(name, q, qd, qdd, tau)
    ours = _np(_robot(name, torch.float64, default_ee=True).end_effector_position(_t(q)))
    _assert_each(name, f"default end-effector (expected tip link {_tip_link(name)})", ours, ref["ee"])


@robot_names
def test_float32_agrees_loosely(name):
    batch = 7
    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    robot = _robot(name, torch.float32)
    q32, qd32 = _t(q, torch.float32), _t(qd, torch.float32)
    M = robot.mass_matrix(q32)
    bias = robot.bias_forces(q32, qd32)
    assert M.dtype == torch.float32 and bias.dtype == torch.float32, (M.dtype, bias.dtype)
    assert tuple(M.shape) == (batch, robot.n_joints, robot.n_joints), tuple(M.shape)
    assert tuple(bias.shape) == (batch, robot.n_joints), tuple(bias.shape)
    _assert_each(name, "float32 mass matrix", _np(M), ref["M"], rtol=RTOL32, atol=ATOL32)
    _assert_each(name, "float32 bias forces", _np(bias), ref["bias"], rtol=RTOL32, atol=ATOL32)


# --- the fast path's entry-by-entry dynamics (neurosmc.robot.unrolled) against the same oracle ----


@robot_names
@batch_sizes
def test_unrolled_dynamics(name, batch):
    from neurosmc.robot import unrolled

    q, qd, qdd, tau = _samples(name, batch)
    ref = _oracle(name, q, qd, qdd, tau)
    model = _robot(name, torch.float64).model
    _assert_each(name, "unrolled mass matrix", _np(unrolled.mass_matrix(model, _t(q))), ref["M"])
    _assert_each(name, "unrolled bias forces", _np(unrolled.bias_forces(model, _t(q), _t(qd))), ref["bias"])
    _assert_each(name, "unrolled forward dynamics", _np(unrolled.forward_dynamics(model, _t(q), _t(qd), _t(tau))),
                 ref["fd"])
    _assert_each(name, "unrolled end effector", _np(unrolled.end_effector_position(model, _t(q))), ref["ee"])


@robot_names
def test_unrolled_dynamics_with_per_seed_payloads(name):
    """Per-seed inertial parameters are (B,) tensors inside the unrolled code, not constants."""
    from neurosmc.robot import unrolled

    batch = 5
    q, qd, _, tau = _samples(name, batch)
    loaded = _robot(name, torch.float64).with_payload(torch.tensor([0.0, 0.5, 1.0, 2.0, 4.0], dtype=torch.float64))
    ours = unrolled.forward_dynamics(loaded.model, _t(q), _t(qd), _t(tau))
    reference = loaded.forward_dynamics(_t(q), _t(qd), _t(tau))  # itself checked against Pinocchio
    torch.testing.assert_close(ours, reference, rtol=1e-10, atol=1e-9)
    bare = unrolled.forward_dynamics(_robot(name, torch.float64).model, _t(q), _t(qd), _t(tau))
    assert (ours[1:] - bare[1:]).abs().max() > 1e-3  # teeth: the payloads change it
    torch.testing.assert_close(ours[0], bare[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_controllers_arm_model_matches_pinocchio(name):
    """The model-based controllers' D̂ a, Ĉ(q, q̇) y (eq. 9's Ĉ(q̇_d + λe), from the bias by
    polarisation) and Ĝ, exact model, against Pinocchio's CRBA, Coriolis matrix and gravity; and a
    mass scale scales all three."""
    from neurosmc.control import ArmModel, ModelError

    q, qd, a, y = _samples(name, 5)
    model, _ = _pin_model(name)
    data = model.createData()
    exact = ArmModel(_robot(name, torch.float64).model)
    got_ma = _np(exact.mass_matrix_times(_t(q), _t(a)))
    got_cy = _np(exact.coriolis_times(_t(q), _t(qd), _t(y)))
    got_g = _np(exact.gravity(_t(q)))
    for b in range(q.shape[0]):
        M = pin.crba(model, data, q[b]).copy()
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q[b], qd[b]).copy()
        np.testing.assert_allclose(got_ma[b], M @ a[b], rtol=RTOL64, atol=ATOL64)
        np.testing.assert_allclose(got_cy[b], C @ y[b], rtol=RTOL64, atol=ATOL64)
        np.testing.assert_allclose(got_g[b], pin.computeGeneralizedGravity(model, data, q[b]), rtol=RTOL64,
                                   atol=ATOL64)
    light = ArmModel(_robot(name, torch.float64).model, ModelError(mass_scale=0.5))
    np.testing.assert_allclose(_np(light.mass_matrix_times(_t(q), _t(a))), 0.5 * got_ma, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(_np(light.coriolis_times(_t(q), _t(qd), _t(y))), 0.5 * got_cy, rtol=1e-12,
                               atol=1e-12)
