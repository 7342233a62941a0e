"""The chain parameters read from a URDF: payloads, lumped fixed links, and input validation.

Pinocchio (its own URDF parser, its own lumping of fixed links) is the oracle for the inertial
parameters and for the dynamics of a payload-carrying arm.

Shapes: B seeds, n joints; a payload model has mass (B, n), com (B, n, 3), inertia_com (B, n, 3, 3).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import oracle

from neurosmc.robot import RigidBodyRobot, asset_path, chain_model_from_urdf

pin = oracle("pinocchio")

SEVEN_DOF_URDF = Path(__file__).resolve().parent / "assets" / "seven_dof_arm.urdf"
URDFS = {"paper_arm": asset_path("three_link_rods.urdf"), "seven_dof_arm": SEVEN_DOF_URDF}
EE_LINK = "ee_link"  # the tool frame of both robots, welded to the last movable body


def _robot(name: str) -> RigidBodyRobot:
    return RigidBodyRobot.from_urdf(URDFS[name])


def _pin_with_payload(name: str, mass: float, lever: np.ndarray | None = None):
    """Pinocchio model of the URDF with a point mass on the last joint's body, at ``lever`` in that
    joint's frame (default: the end-effector frame's origin). Returns (model, lever used)."""
    model = pin.buildModelFromUrdf(str(URDFS[name]))
    frame = model.frames[model.getFrameId(EE_LINK, pin.FrameType.BODY)]
    last = model.njoints - 1
    assert frame.parentJoint == last, "the tool frame should hang off the last joint"
    if lever is None:
        lever = frame.placement.translation.copy()
    model.inertias[last] = model.inertias[last] + pin.Inertia(mass, lever, np.zeros((3, 3)))
    return model, lever


def _mass_matrix_and_gravity(model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle only
    return M, pin.computeGeneralizedGravity(model, data, q).copy()


def _configurations(n: int, batch: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(batch, n, generator=g, dtype=torch.float64) * 2 - 1) * math.pi  # (B, n)


# one payload per seed, zero included; 3 and 7 seeds (awkward batch sizes)
PAYLOADS = {3: (0.0, 1.3, 7.5), 7: (2.0, 0.0, 0.25, 4.8, 10.0, 0.6, 3.3)}


@pytest.mark.parametrize("name", tuple(URDFS))
@pytest.mark.parametrize("batch", tuple(PAYLOADS))
def test_payload_matches_pinocchio(name, batch):
    robot = _robot(name)
    payload = torch.tensor(PAYLOADS[batch], dtype=torch.float64)  # (B,)
    loaded = robot.with_payload(payload)
    n = robot.n_joints
    assert loaded.model.mass.shape == (batch, n)
    assert loaded.model.com.shape == (batch, n, 3)
    assert loaded.model.inertia_com.shape == (batch, n, 3, 3)
    q = _configurations(n, batch, seed=batch)
    M = loaded.mass_matrix(q).numpy()  # (B, n, n)
    G = loaded.gravity(q).numpy()  # (B, n)
    M_bare = robot.mass_matrix(q).numpy()
    for b, m in enumerate(PAYLOADS[batch]):
        model, lever = _pin_with_payload(name, m)
        if name == "paper_arm":  # eq. setup: the tool point is 0.43 m along link 3's x axis
            np.testing.assert_allclose(lever, [0.43, 0.0, 0.0], atol=1e-15)
        M_ref, G_ref = _mass_matrix_and_gravity(model, q[b].numpy())
        np.testing.assert_allclose(M[b], M_ref, rtol=1e-10, atol=1e-10, err_msg=f"{name} seed {b}, payload {m}")
        np.testing.assert_allclose(G[b], G_ref, rtol=1e-10, atol=1e-10, err_msg=f"{name} seed {b}, payload {m}")
        if m > 0:  # teeth: the payload does change the dynamics
            assert np.abs(M[b] - M_bare[b]).max() > 1e-3 * m
        else:
            np.testing.assert_allclose(M[b], M_bare[b], rtol=0, atol=1e-13)


def test_payload_at_explicit_position_matches_pinocchio():
    name, batch = "seven_dof_arm", 3
    robot = _robot(name)
    position = np.array([0.05, -0.11, 0.2])
    payload = (0.7, 0.0, 2.4)
    loaded = robot.with_payload(torch.tensor(payload, dtype=torch.float64), torch.tensor(position))
    q = _configurations(robot.n_joints, batch, seed=17)
    M, G = loaded.mass_matrix(q).numpy(), loaded.gravity(q).numpy()
    for b, m in enumerate(payload):
        M_ref, G_ref = _mass_matrix_and_gravity(_pin_with_payload(name, m, position)[0], q[b].numpy())
        np.testing.assert_allclose(M[b], M_ref, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(G[b], G_ref, rtol=1e-10, atol=1e-10)


def test_payloads_and_mass_scales_compose(paper_arm):
    """Two payloads at the end effector are their sum; a payload goes on top of per-seed mass
    scales; a payload for another number of seeds is refused."""
    q = torch.tensor([[0.3, -0.4, 0.9], [1.0, 0.2, -0.5]], dtype=torch.float64)
    twice = paper_arm.with_payload(torch.tensor([1.0, 2.0], dtype=torch.float64)).with_payload(
        torch.tensor([0.5, 0.25], dtype=torch.float64))
    once = paper_arm.with_payload(torch.tensor([1.5, 2.25], dtype=torch.float64))
    torch.testing.assert_close(twice.mass_matrix(q), once.mass_matrix(q), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(twice.gravity(q), once.gravity(q), rtol=1e-12, atol=1e-12)
    scales = torch.tensor([0.5, 2.0], dtype=torch.float64)
    scaled = paper_arm.with_mass_scale(scales)
    torch.testing.assert_close(scaled.gravity(q), scales[:, None] * paper_arm.gravity(q), rtol=1e-12, atol=1e-12)
    both = scaled.with_payload(torch.tensor([1.0, 0.0], dtype=torch.float64))
    torch.testing.assert_close(both.mass_matrix(q)[1], scaled.mass_matrix(q)[1], rtol=1e-12, atol=1e-12)
    assert not torch.allclose(both.mass_matrix(q)[0], scaled.mass_matrix(q)[0])
    with pytest.raises(ValueError, match="2 payloads for a model of 3 seeds"):
        paper_arm.with_mass_scale(torch.ones(3, dtype=torch.float64)).with_payload(torch.ones(2, dtype=torch.float64))
    with pytest.raises(ValueError, match="positive"):
        paper_arm.with_mass_scale(torch.tensor([1.0, -1.0], dtype=torch.float64))


# --- lumped fixed links ---------------------------------------------------------------------------


def _moving_link_masses(path: Path) -> dict[str, float]:
    """Masses of the URDF links that move, i.e. all but those welded to the root by fixed joints only."""
    root = ET.parse(path).getroot()
    masses = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        masses[link.get("name")] = 0.0 if mass is None else float(mass.get("value"))
    children: dict[str, list[tuple[str, str]]] = {}
    for joint in root.iter("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(
            (joint.get("type"), joint.find("child").get("link"))
        )
    parents = {child for kids in children.values() for _, child in kids}
    (base,) = set(masses) - parents
    welded, stack = set(), [base]
    while stack:
        name = stack.pop()
        welded.add(name)
        stack.extend(child for kind, child in children.get(name, []) if kind == "fixed")
    return {name: m for name, m in masses.items() if name not in welded}


@pytest.mark.parametrize("name", tuple(URDFS))
def test_total_mass_includes_welded_links(name):
    robot = _robot(name)
    moving = _moving_link_masses(URDFS[name])
    total = robot.model.mass.sum().item()
    assert total == pytest.approx(sum(moving.values()), rel=1e-14)
    if name == "seven_dof_arm":
        # sensor_link (6.5 kg) rides on joint 3's body and ee_link (0.3 kg) on joint 7's; the
        # base (4 kg, welded to the world) does not move and is not part of any body
        assert "base_link" not in moving and "sensor_link" in moving and "ee_link" in moving
        assert robot.model.mass[2].item() == pytest.approx(moving["link3"] + moving["sensor_link"], rel=1e-14)
        assert robot.model.mass[6].item() == pytest.approx(moving["link7"] + moving["ee_link"], rel=1e-14)


@pytest.mark.parametrize("name", tuple(URDFS))
def test_body_inertias_match_pinocchio(name):
    """Per-body mass, centre of mass and rotational inertia (about the com, body frame) equal
    Pinocchio's, which lumps fixed links into the parent joint's body with its own code."""
    model = chain_model_from_urdf(URDFS[name], EE_LINK)
    ref = pin.buildModelFromUrdf(str(URDFS[name]))
    assert model.n_joints == ref.njoints - 1
    for i in range(model.n_joints):
        inertia = ref.inertias[i + 1]
        np.testing.assert_allclose(model.mass[i].item(), inertia.mass, rtol=1e-14)
        np.testing.assert_allclose(model.com[i].numpy(), inertia.lever, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.inertia_com[i].numpy(), inertia.inertia, rtol=1e-10, atol=1e-14)


# --- validation -----------------------------------------------------------------------------------


def _link(name: str, mass: float = 1.0) -> str:
    return (
        f'<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )


def _joint(name: str, kind: str, parent: str, child: str) -> str:
    limit = '<limit effort="10" velocity="1" lower="-1" upper="1"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{limit}</joint>'
    )


def _write(tmp_path: Path, links: list[str], joints: list[str]) -> Path:
    path = tmp_path / "robot.urdf"
    body = "".join(_link(n) for n in links) + "".join(joints)
    path.write_text(f'<?xml version="1.0"?><robot name="tiny"><link name="world"/>{body}</robot>')
    return path


def test_tiny_urdf_helper_builds_a_valid_robot(tmp_path):
    """The helper's baseline (a 2-joint chain) loads, so the failures below are due to the one change."""
    path = _write(tmp_path, ["a", "b"], [_joint("j1", "revolute", "world", "a"), _joint("j2", "revolute", "a", "b")])
    robot = RigidBodyRobot.from_urdf(path)
    assert robot.n_joints == 2 and robot.model.end_effector == "b"


def test_missing_urdf_file(tmp_path):
    missing = tmp_path / "no_such_robot.urdf"
    with pytest.raises(ValueError, match="URDF file not found"):
        RigidBodyRobot.from_urdf(missing)
    with pytest.raises(ValueError, match="URDF file not found"):
        RigidBodyRobot.from_urdf("no_such_robot.urdf")  # neither a file nor a shipped asset
    with pytest.raises(ValueError, match="URDF file not found"):
        chain_model_from_urdf(missing)


def test_malformed_urdf(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ValueError, match="cannot parse URDF"):
        RigidBodyRobot.from_urdf(path)


def test_unknown_end_effector(paper_arm):
    with pytest.raises(ValueError, match="'gripper' is not in"):
        RigidBodyRobot.from_urdf(paper_arm.urdf_path, end_effector="gripper")


def test_prismatic_joint_on_the_chain(tmp_path):
    joints = [_joint("j1", "revolute", "world", "a"), _joint("slide", "prismatic", "a", "b")]
    path = _write(tmp_path, ["a", "b"], joints)
    with pytest.raises(ValueError, match="'slide' is prismatic"):
        RigidBodyRobot.from_urdf(path)


@pytest.mark.parametrize("parent", ["a", "world"])
@pytest.mark.parametrize("kind", ["revolute", "continuous", "prismatic"])
def test_movable_joint_branching_off_the_chain(tmp_path, kind, parent):
    joints = [
        _joint("j1", "revolute", "world", "a"),
        _joint("j2", "revolute", "a", "b"),
        _joint("spur", kind, parent, "side"),
    ]
    path = _write(tmp_path, ["a", "b", "side"], joints)
    with pytest.raises(ValueError, match="'spur' branches off the chain"):
        RigidBodyRobot.from_urdf(path, end_effector="b")


def test_fixed_branch_is_lumped_not_rejected(tmp_path):
    """A link welded off the chain is part of its body: its mass counts, no error."""
    joints = [
        _joint("j1", "revolute", "world", "a"),
        _joint("j2", "revolute", "a", "b"),
        _joint("weld", "fixed", "a", "side"),
    ]
    path = _write(tmp_path, ["a", "b", "side"], joints)
    robot = RigidBodyRobot.from_urdf(path, end_effector="b")
    torch.testing.assert_close(robot.model.mass, torch.tensor([2.0, 1.0], dtype=torch.float64))


def _edited_urdf(tmp_path, old: str, new: str):
    text = asset_path("three_link_rods.urdf").read_text()
    assert old in text
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, words", [
    ('<mass value="4.8"/>', '<mass value="-4.8"/>', "a mass must be a non-negative number"),
    ('<mass value="4.8"/>', '<mass value="nan"/>', "a mass must be a non-negative number"),
    ('ixx="0" ixy="0" ixz="0" iyy="0.07396"', 'ixx="1.0" ixy="0" ixz="0" iyy="0.07396"',
     "an inertia no rigid body has"),
    ('iyy="0.07396" iyz="0" izz="0.07396"', 'iyy="-0.07396" iyz="0" izz="0.07396"', "an inertia no rigid body has"),
    ('<mass value="4.8"/>\n      <!-- slender rod along x: 4.8 * 0.43^2 / 12 -->\n      '
     '<inertia ixx="0" ixy="0" ixz="0" iyy="0.07396" iyz="0" izz="0.07396"/>',
     '<mass value="0.0"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
     "mass matrix is singular (joint 'joint3' moves no mass"),
], ids=["negative_mass", "nan_mass", "moment_too_large", "negative_moment", "massless_tip"])
def test_a_physically_impossible_or_singular_urdf_is_refused(tmp_path, old, new, words):
    """Each a one-line error naming the link or joint, when the robot is built (before any run)."""
    with pytest.raises(ValueError) as info:
        RigidBodyRobot.from_urdf(_edited_urdf(tmp_path, old, new))
    assert words in str(info.value) and "\n" not in str(info.value)
