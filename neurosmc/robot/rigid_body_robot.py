"""A robot arm from a URDF: kinematics from pytorch-kinematics, batched dynamics of our own.

Shapes: B batch, n joints. Every method takes q, qd, ... as (B, n) tensors.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pytorch_kinematics as pk
import torch

from neurosmc.robot import dynamics
from neurosmc.robot.chain_model import (
    ChainModel,
    chain_model_from_urdf,
    origin_transform,
    quiet_urdf_parser,
    read_urdf,
)

ASSETS = Path(__file__).resolve().parent.parent / "assets"


def asset_path(name: str) -> Path:
    """Path of a URDF shipped with neurosmc (``neurosmc/assets``)."""
    return ASSETS / name


EXAMPLE_ROBOT_DATA = "example-robot-data:"  # a URDF of that package: example-robot-data:<robots/...>


def example_robot_data_urdf(relative: str) -> Path:
    """A URDF of the ``example-robot-data`` package (installed with neurosmc's ``robots`` extra),
    by its path under the package's ``robots`` directory; a one-line error when it is absent."""
    from importlib import metadata

    try:
        distribution = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ValueError(f"{EXAMPLE_ROBOT_DATA}{relative} needs the example-robot-data package: "
                         "pip install 'neurosmc[robots]'") from None
    path = Path(distribution.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{relative}"))
    if not path.is_file():
        raise ValueError(f"example-robot-data has no robots/{relative}")
    return path


def resolve_urdf(path: str | Path) -> Path:
    """An existing file path as is; ``example-robot-data:<path>`` a URDF of that package (see
    :func:`example_robot_data_urdf`); otherwise a name of a shipped asset."""
    if str(path).startswith(EXAMPLE_ROBOT_DATA):
        return example_robot_data_urdf(str(path)[len(EXAMPLE_ROBOT_DATA):])
    path = Path(path)
    if path.is_file():
        return path
    shipped = asset_path(path.name)
    if not path.is_absolute() and shipped.is_file():
        return shipped
    raise ValueError(f"URDF file not found: {path} (nor a shipped asset of that name)")


def _serial_chain(path: Path, end_effector: str, dtype: torch.dtype, device) -> pk.SerialChain:
    """pytorch-kinematics chain with joint placements and axes taken in float64.

    pytorch-kinematics' URDF reader converts rpy angles and axes in float32; we rebuild those
    two fields from the same URDF in float64 so kinematics agree with the dynamics to 1e-12.
    """
    text = path.read_text()
    with quiet_urdf_parser():
        chain = pk.build_chain_from_urdf(text)
    joints = {j.name: j for j in read_urdf(path).joints}
    stack = [chain._root]
    while stack:
        frame = stack.pop()
        stack.extend(frame.children)
        frame.link.offset = None
        joint = joints.get(frame.joint.name)
        if joint is None:
            continue
        frame.joint.offset = pk.Transform3d(
            matrix=torch.tensor(origin_transform(joint.origin), dtype=torch.float64)[None]
        )
        if frame.joint.joint_type != "fixed":
            axis = torch.tensor(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=torch.float64)
            frame.joint.axis = axis / axis.norm()
    serial = pk.SerialChain(chain, end_effector, dtype=torch.float64)
    return serial.to(dtype=dtype, device=device)


def _check_mass_matrix(model: ChainModel, path: Path) -> None:
    """The arm's mass matrix is positive definite (at q = 0 and at two other configurations): a
    joint that moves no mass or inertia (a link without inertia at the end, say) makes the forward
    dynamics singular. A one-line ``ValueError`` naming the first such joint."""
    n = model.n_joints
    q = torch.stack([torch.zeros(n), torch.linspace(-1.3, 1.7, n), torch.linspace(2.1, -0.9, n)]).to(torch.float64)
    mass = dynamics.mass_matrix_from(model, dynamics.kinematics(model, q))
    scale = float(mass.diagonal(dim1=-2, dim2=-1).abs().max().clamp_min(1e-300))
    smallest = torch.linalg.eigvalsh(mass)[:, 0]
    if bool((smallest > 1e-12 * scale).all()):
        return
    worst = int(smallest.argmin())
    joint = int(mass[worst].diagonal().argmin())
    raise ValueError(f"{path.name}: the arm's mass matrix is singular (joint {model.joint_names[joint]!r} moves no "
                     "mass or inertia: a link without inertia?)")


class RigidBodyRobot:
    """A serial revolute arm: its parameters and the batched algorithms over them.

    Build with :meth:`from_urdf`. ``model`` (a :class:`ChainModel`) is immutable; methods are pure
    functions of it and of the state, differentiable by autograd.
    """

    def __init__(self, model: ChainModel, chain: pk.SerialChain, urdf_path: Path,
                 locked_joints: tuple[str, ...] = ()):
        self.model = model
        self.chain = chain
        self.urdf_path = urdf_path
        self.locked_joints = tuple(locked_joints)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        dtype: torch.dtype = torch.float64,
        device: str | torch.device = "cpu",
        end_effector: str | None = None,
        locked_joints: Sequence[str] = (),
    ) -> RigidBodyRobot:
        """Read the chain from the URDF's root to ``end_effector`` (default: the deepest link);
        ``locked_joints`` off the chain (a gripper's) are held at zero and welded to it."""
        path = resolve_urdf(path)
        model = chain_model_from_urdf(path, end_effector, tuple(locked_joints))
        _check_mass_matrix(model, path)
        chain = _serial_chain(path, model.end_effector, dtype, device)
        return cls(model.to(dtype=dtype, device=device), chain, path, tuple(locked_joints))

    def like(self, dtype: torch.dtype, device: str | torch.device = "cpu") -> RigidBodyRobot:
        """The same arm (URDF, end effector, locked joints) in another dtype or on another device,
        without per-seed parameters."""
        return RigidBodyRobot.from_urdf(self.urdf_path, dtype, device, self.model.end_effector, self.locked_joints)

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    @property
    def dtype(self) -> torch.dtype:
        return self.model.axis.dtype

    @property
    def device(self) -> torch.device:
        return self.model.axis.device

    def effort_limits(self) -> torch.Tensor:
        """The URDF's ``effort`` limit of each joint (N·m), (n,) float64; a one-line ``ValueError``
        naming the joints whose URDF gives none (or zero)."""
        _, high = self.chain.get_joint_effort_limits()
        limits = torch.as_tensor(high, dtype=torch.float64)
        names = self.chain.get_joint_parameter_names()
        missing = [name for name, value in zip(names, limits.tolist(), strict=True)
                   if not (math.isfinite(value) and value > 0)]
        if missing:
            raise ValueError(f"{self.urdf_path.name} gives no effort limit for joint(s) {', '.join(missing)}")
        return limits

    def with_mass_scale(self, scale: torch.Tensor) -> RigidBodyRobot:
        """A robot whose links' masses and inertias are scaled per seed: scale (B,), or (B, L) per
        seed and link."""
        return RigidBodyRobot(self.model.with_mass_scale(scale), self.chain, self.urdf_path, self.locked_joints)

    def with_payload(self, payload_mass: torch.Tensor, position: torch.Tensor | None = None) -> RigidBodyRobot:
        """A robot whose last body carries a per-seed point mass. payload_mass: (B,)."""
        return RigidBodyRobot(self.model.with_payload(payload_mass, position), self.chain, self.urdf_path,
                              self.locked_joints)

    # --- kinematics (pytorch-kinematics) -------------------------------------------------------
    def end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """q: (B, n) -> (B, 3) end-effector position in the world frame."""
        return self.chain.forward_kinematics(q).get_matrix()[:, :3, 3]

    def position_and_jacobian(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """q: (B, n) -> the end-effector position (B, 3) and the position rows of its geometric
        Jacobian (B, 3, n), from one pass of the kinematics."""
        jacobian, pose = self.chain.jacobian(q, ret_eef_pose=True)
        return pose[:, :3, 3], jacobian[:, :3]

    def jacobian(self, q: torch.Tensor) -> torch.Tensor:
        """q: (B, n) -> (B, 6, n) geometric Jacobian of the end effector (linear rows first)."""
        return self.chain.jacobian(q)

    # --- dynamics (ours) -------------------------------------------------------------------------
    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        """q: (B, n) -> M(q): (B, n, n)."""
        return dynamics.mass_matrix_from(self.model, dynamics.kinematics(self.model, q))

    def bias_forces(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """q, qd: (B, n) -> C(q, qd) qd + G(q): (B, n), no friction."""
        return dynamics.inverse_dynamics_from(self.model, dynamics.kinematics(self.model, q), qd, None)

    def gravity(self, q: torch.Tensor) -> torch.Tensor:
        """q: (B, n) -> G(q): (B, n)."""
        return dynamics.inverse_dynamics_from(self.model, dynamics.kinematics(self.model, q), None, None)

    def inverse_dynamics(self, q: torch.Tensor, qd: torch.Tensor, qdd: torch.Tensor) -> torch.Tensor:
        """q, qd, qdd: (B, n) -> tau = M qdd + C qd + G: (B, n)."""
        return dynamics.inverse_dynamics_from(self.model, dynamics.kinematics(self.model, q), qd, qdd)

    def forward_dynamics(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """q, qd, tau: (B, n) -> qdd solving M qdd = tau - C qd - G: (B, n), no friction."""
        return dynamics.forward_dynamics(self.model, q, qd, tau)

    def kinetic_energy(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """(B,) ½ qdᵀ M(q) qd."""
        return 0.5 * torch.einsum("bi,bij,bj->b", qd, self.mass_matrix(q), qd)

    def potential_energy(self, q: torch.Tensor) -> torch.Tensor:
        """(B,) gravitational potential energy, zero at the world origin."""
        return dynamics.potential_energy_from(self.model, dynamics.kinematics(self.model, q))

    def body_end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """(B, 3) end-effector position from the dynamics' own kinematics (cross-checks pk)."""
        return dynamics.kinematics(self.model, q).end_effector

    def __repr__(self) -> str:
        return f"RigidBodyRobot({self.urdf_path.name}, n_joints={self.n_joints}, dtype={self.dtype})"
