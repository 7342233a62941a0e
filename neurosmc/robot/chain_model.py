"""The parameters of a serial chain of revolute joints, read from a URDF.

Notation used throughout ``neurosmc.robot``:
    B  batch (seeds), n  movable joints, 3  Cartesian components.

A *body* is the child link of a movable joint together with every link welded to it by fixed
joints; its frame is the child link's frame. Links welded to the world before the first movable
joint carry no dynamics and are folded into the first joint's placement.

This module reads numbers only; the algorithms live in ``neurosmc.robot.dynamics``.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from pytorch_kinematics.urdf_parser_py.urdf import URDF

_MOVABLE = ("revolute", "continuous")


@dataclasses.dataclass(frozen=True)
class ChainModel:
    """Immutable parameters of an n-joint serial chain (Pinocchio's ``Model``, batched-friendly).

    Fields (all tensors of one dtype and device):
        joint_rotation:  (n, 3, 3) rotation of joint i's frame in the previous body's frame.
        joint_position:  (n, 3) origin of joint i's frame in the previous body's frame.
        axis:            (n, 3) unit rotation axis of joint i in its own frame.
        mass:            (..., n) body masses; a leading batch dimension is allowed (payloads).
        com:             (..., n, 3) centres of mass in body frames.
        inertia_com:     (..., n, 3, 3) rotational inertia about the centre of mass, body frame.
        ee_body:         index of the body the end-effector frame is welded to.
        ee_position:     (3,) end-effector origin in that body's frame.
        gravity:         (3,) gravitational acceleration in the world frame.
        joint_names:     names of the movable joints, root to tip.
    """

    joint_rotation: torch.Tensor
    joint_position: torch.Tensor
    axis: torch.Tensor
    mass: torch.Tensor
    com: torch.Tensor
    inertia_com: torch.Tensor
    ee_body: int
    ee_position: torch.Tensor
    gravity: torch.Tensor
    joint_names: tuple[str, ...]
    end_effector: str

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)  # a plain int, also while a graph is being traced

    @functools.cached_property
    def base_position(self) -> torch.Tensor:
        """(3,) world position of the first joint."""
        return self.joint_position[0].clone()

    @functools.cached_property
    def joint_motion_terms(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(P, P K, P K²), each (n, 3, 3), with P the joint placement and K = [axis]×, so that the
        joint's rotation in its parent body is P + sin(q) P K + (1 − cos(q)) P K² (Rodrigues)."""
        zero = torch.zeros_like(self.axis[:, 0])
        x, y, z = self.axis.unbind(-1)
        k = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=-1).reshape(-1, 3, 3)
        p = self.joint_rotation
        return p, p @ k, p @ k @ k

    @functools.cached_property
    def body_vectors(self) -> torch.Tensor:
        """(..., n, 3, 6) body-fixed vectors as columns: joint axis, centre of mass, the next
        joint's origin (for the last body: the end effector when welded to it), and the three
        principal axes of inertia Q."""
        following = torch.zeros_like(self.joint_position)
        following[:-1] = self.joint_position[1:]
        if self.ee_body == self.n_joints - 1:
            following[-1] = self.ee_position
        axis, following = torch.broadcast_tensors(self.axis, following)
        axis = axis.expand_as(self.com)
        following = following.expand_as(self.com)
        vectors = torch.stack([axis, self.com, following], dim=-1)
        return torch.cat([vectors, self._principal[1]], dim=-1)  # (..., n, 3, 6)

    @functools.cached_property
    def _principal(self) -> tuple[torch.Tensor, torch.Tensor]:
        moments, axes = torch.linalg.eigh(self.inertia_com)
        return moments, axes

    @functools.cached_property
    def principal_moments(self) -> torch.Tensor:
        """(..., n, 3) principal moments d of I = Q diag(d) Qᵀ (about the centre of mass)."""
        return self._principal[0]

    @functools.cached_property
    def composite_mass(self) -> torch.Tensor:
        """(..., n) mass of bodies i..n-1."""
        return self.mass @ self.suffix_ones.T

    @functools.cached_property
    def eye3(self) -> torch.Tensor:
        return torch.eye(3, dtype=self.axis.dtype, device=self.axis.device)

    @functools.cached_property
    def base_acceleration(self) -> torch.Tensor:
        """(6,) spatial acceleration of the base that stands for gravity: (0, −g)."""
        return torch.cat([torch.zeros_like(self.gravity), -self.gravity])

    @functools.cached_property
    def suffix_ones(self) -> torch.Tensor:
        """(n, n) upper-triangular ones: ``suffix_ones @ x`` sums x over links i..n-1."""
        return torch.triu(torch.ones(self.n_joints, self.n_joints, dtype=self.axis.dtype, device=self.axis.device))

    def to(self, dtype: torch.dtype | None = None, device: torch.device | str | None = None) -> ChainModel:
        changes = {
            f.name: getattr(self, f.name).to(dtype=dtype, device=device)
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), torch.Tensor)
        }
        return dataclasses.replace(self, **changes)

    def with_mass_scale(self, scale: torch.Tensor) -> ChainModel:
        """Every body's mass and rotational inertia times ``scale``: (B,), one value per seed, or
        (B, L), one per seed and body (a model error of the links' masses; the centres of mass stay).

        Returns:
            a model whose ``mass``, ``com`` and ``inertia_com`` have a leading batch dimension B.
        """
        if self.mass.dim() != 1:
            raise ValueError("with_mass_scale: the model already carries per-seed inertial parameters")
        scale = scale.to(self.mass)
        bodies = self.mass.shape[0]
        if scale.dim() not in (1, 2) or (scale.dim() == 2 and scale.shape[1] != bodies) \
                or not bool(torch.isfinite(scale).all()) or bool((scale <= 0).any()):
            raise ValueError(f"with_mass_scale: one positive finite scale per seed (B,), or per seed and body "
                             f"(B, {bodies})")
        batch = scale.shape[0]
        per_body = scale[:, None] if scale.dim() == 1 else scale  # (B, 1) or (B, L)
        return dataclasses.replace(self, mass=self.mass * per_body, com=self.com.expand(batch, -1, -1).clone(),
                                   inertia_com=self.inertia_com * per_body[:, :, None, None])

    def with_payload(self, payload_mass: torch.Tensor, position: torch.Tensor | None = None) -> ChainModel:
        """Add a point mass to the last body, one value per seed.

        Args:
            payload_mass: (B,) kg added to the last body (may be zero).
            position: (3,) where it sits in the last body's frame; defaults to the end effector
                when it is welded to the last body, else to the last body's origin.
        Returns:
            a model whose ``mass``, ``com`` and ``inertia_com`` have a leading batch dimension B.
        """
        last = self.n_joints - 1
        if position is None:
            position = self.ee_position if self.ee_body == last else torch.zeros_like(self.ee_position)
        payload_mass = payload_mass.to(self.mass)
        position = position.to(self.mass)
        batch = payload_mass.shape[0]
        if self.mass.dim() != 1 and self.mass.shape[0] != batch:
            raise ValueError(f"with_payload: {batch} payloads for a model of {self.mass.shape[0]} seeds")
        mass = self.mass.expand(batch, -1).clone()  # (B, n): shared or per-seed already (a mass scale)
        com = self.com.expand(batch, -1, -1).clone()  # (B, n, 3)
        inertia = self.inertia_com.expand(batch, -1, -1, -1).clone()  # (B, n, 3, 3)
        m0, c0 = mass[:, last], com[:, last]  # (B,), (B, 3)
        m_total = m0 + payload_mass  # (B,)
        c_new = (m0[:, None] * c0 + payload_mass[:, None] * position) / m_total[:, None].clamp_min(1e-300)
        inertia[:, last] = (
            _shift_inertia(inertia[:, last], m0, c0 - c_new)
            + _shift_inertia(torch.zeros_like(inertia[:, last]), payload_mass, position - c_new)
        )
        mass[:, last] = m_total
        com[:, last] = c_new
        return dataclasses.replace(self, mass=mass, com=com, inertia_com=inertia)


def _shift_inertia(inertia_com: torch.Tensor, mass: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
    """Parallel-axis theorem: inertia about a point displaced by -offset from the centre of mass.

    inertia_com: (..., 3, 3), mass: (...,), offset: (..., 3) -> (..., 3, 3)
    """
    mass = torch.as_tensor(mass, dtype=offset.dtype, device=offset.device)
    eye = torch.eye(3, dtype=offset.dtype, device=offset.device)
    sq = (offset * offset).sum(-1)[..., None, None]
    outer = offset[..., :, None] * offset[..., None, :]
    return inertia_com + mass[..., None, None] * (sq * eye - outer)


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def origin_transform(origin) -> np.ndarray:
    """(4, 4) homogeneous transform of a URDF ``<origin>`` (identity when absent), in float64."""
    out = np.eye(4)
    if origin is not None:
        out[:3, :3] = _rpy_matrix(origin.rpy if origin.rpy is not None else (0.0, 0.0, 0.0))
        out[:3, 3] = origin.xyz if origin.xyz is not None else (0.0, 0.0, 0.0)
    return out


def _link_inertial(link) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com (3,), inertia about com (3, 3)) of one URDF link, in the link frame. A mass that
    is negative or not finite, or an inertia that no rigid body has (a negative principal moment,
    or one larger than the other two together), is a one-line ``ValueError``."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    placement = origin_transform(inertial.origin)
    i = inertial.inertia
    local = np.array([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]], dtype=float)
    if not (np.isfinite(inertial.mass) and inertial.mass >= 0 and np.isfinite(local).all()):
        raise ValueError(f"link {link.name!r} has mass {inertial.mass} and inertia {local.tolist()}: a mass must "
                         "be a non-negative number and an inertia finite")
    moments = np.linalg.eigvalsh(local)
    tolerance = 1e-9 * max(1.0, float(np.abs(moments).max()))
    if moments[0] < -tolerance or moments[2] > moments[0] + moments[1] + tolerance:
        raise ValueError(f"link {link.name!r} has an inertia no rigid body has (principal moments "
                         f"{[round(float(m), 6) for m in moments]}: each must be non-negative and at most the "
                         "sum of the other two)")
    rot = placement[:3, :3]
    return float(inertial.mass), placement[:3, 3].copy(), rot @ local @ rot.T


def _combine(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Lump rigid parts given as (mass, com, inertia about com) in one frame into one."""
    mass = sum(m for m, _, _ in parts)
    if mass <= 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, ic in parts:
        d = c - com
        inertia += ic + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


@contextlib.contextmanager
def quiet_urdf_parser():
    """The URDF parser's notes on attributes and tags it does not know (a simulator's own, like
    a joint's ``mu_coulomb``) are not written to stderr while this is open: they are not errors."""
    from pytorch_kinematics.urdf_parser_py.xml_reflection import core

    before = core.on_error
    core.on_error = lambda message: None
    try:
        yield
    finally:
        core.on_error = before


def read_urdf(path: str | Path) -> URDF:
    """Parse a URDF file; a missing or malformed file is a one-line ``ValueError``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"URDF file not found: {path}")
    try:
        with quiet_urdf_parser():
            return URDF.from_xml_string(path.read_text())
    except Exception as exc:  # the parser raises many kinds; the user needs the file name
        raise ValueError(f"cannot parse URDF {path}: {exc}") from None


def chain_model_from_urdf(path: str | Path, end_effector: str | None = None,
                          locked_joints: Sequence[str] = ()) -> ChainModel:
    """Read the serial chain from the URDF's root link to ``end_effector`` (default: the deepest link).

    ``locked_joints``: movable joints off the chain (a gripper's fingers) held at their zero
    position, their links welded to the chain as if the joints were fixed.

    Raises ``ValueError`` for a prismatic or floating joint on the chain, for a movable joint that
    branches off it unlocked, and for a locked joint that is not in the file or is on the chain.
    """
    urdf = read_urdf(path)
    child_joints: dict[str, list] = {}
    locked = set(locked_joints)
    unknown = sorted(locked - {joint.name for joint in urdf.joints})
    if unknown:
        raise ValueError(f"locked joints {unknown} are not in {path}")
    for joint in urdf.joints:
        if joint.name in locked:  # welded at zero: its origin is the child's placement
            joint = copy.copy(joint)
            joint.type = "fixed"
        child_joints.setdefault(joint.parent, []).append(joint)
    links = {link.name: link for link in urdf.links}
    root = urdf.get_root()

    if end_effector is None:
        end_effector = _deepest_link(root, child_joints)
    if end_effector not in links:
        raise ValueError(f"end-effector link {end_effector!r} is not in {path}")
    path_joints = _joints_to(root, end_effector, child_joints)
    if path_joints is None:
        raise ValueError(f"link {end_effector!r} is not reachable from the root {root!r}")
    on_path = {j.name for j in path_joints}
    if locked & on_path:
        raise ValueError(f"locked joints {sorted(locked & on_path)} are on the chain to {end_effector!r}; only "
                         "joints off it (a gripper's) can be locked")

    rotations, positions, axes, names = [], [], [], []
    inertials: list[list[tuple[float, np.ndarray, np.ndarray]]] = []
    pending = np.eye(4)  # transform from the current body frame to the frame being walked
    ee_body, ee_pose = -1, np.eye(4)
    _collect_welded(root, pending, links, child_joints, on_path, [])  # branches off the base: fixed only
    for joint in path_joints:
        if joint.type not in _MOVABLE + ("fixed",):
            raise ValueError(f"joint {joint.name!r} is {joint.type}; only revolute chains are supported")
        placement = pending @ origin_transform(joint.origin)
        if joint.type == "fixed":
            pending = placement
        else:
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            if np.linalg.norm(axis) == 0.0:
                raise ValueError(f"joint {joint.name!r} has a zero axis")
            rotations.append(placement[:3, :3])
            positions.append(placement[:3, 3])
            axes.append(axis / np.linalg.norm(axis))
            names.append(joint.name)
            inertials.append([])
            pending = np.eye(4)
        # links welded to the world before the first joint carry no dynamics (but are checked)
        _collect_welded(joint.child, pending, links, child_joints, on_path, inertials[-1] if inertials else [])
        if joint.child == end_effector:
            ee_body, ee_pose = len(names) - 1, pending
    if not names:
        raise ValueError(f"no movable joint between {root!r} and {end_effector!r}")
    if ee_body < 0:
        raise ValueError(f"end effector {end_effector!r} is welded to the world")

    bodies = [_combine(parts) for parts in inertials]

    def f64(x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, dtype=np.float64))

    return ChainModel(
        joint_rotation=f64(np.stack(rotations)),
        joint_position=f64(np.stack(positions)),
        axis=f64(np.stack(axes)),
        mass=f64([m for m, _, _ in bodies]),
        com=f64(np.stack([c for _, c, _ in bodies])),
        inertia_com=f64(np.stack([i for _, _, i in bodies])),
        ee_body=ee_body,
        ee_position=f64(ee_pose[:3, 3]),
        gravity=f64([0.0, 0.0, -9.81]),
        joint_names=tuple(names),
        end_effector=end_effector,
    )


def _deepest_link(root: str, child_joints: dict) -> str:
    best, best_depth = root, 0
    stack = [(root, 0)]
    while stack:
        name, depth = stack.pop()
        if depth > best_depth:
            best, best_depth = name, depth
        stack.extend((j.child, depth + 1) for j in child_joints.get(name, []))
    return best


def _joints_to(start: str, target: str, child_joints: dict) -> list | None:
    if start == target:
        return []
    for joint in child_joints.get(start, []):
        rest = _joints_to(joint.child, target, child_joints)
        if rest is not None:
            return [joint, *rest]
    return None


def _collect_welded(link_name, pose, links, child_joints, on_path, parts) -> None:
    """Add ``link_name`` (at ``pose`` in the body frame) and every off-chain link welded to it."""
    mass, com, inertia = _link_inertial(links[link_name])
    if mass > 0.0:
        rot = pose[:3, :3]
        parts.append((mass, rot @ com + pose[:3, 3], rot @ inertia @ rot.T))
    for joint in child_joints.get(link_name, []):
        if joint.name in on_path:
            continue
        if joint.type != "fixed":
            raise ValueError(f"joint {joint.name!r} branches off the chain; only serial chains are supported")
        _collect_welded(joint.child, pose @ origin_transform(joint.origin), links, child_joints, on_path, parts)
