"""A robot arm from a URDF: kinematics from pytorch-kinematics, batched dynamics of our own.

Shapes: B batch, n joints. Every method takes q, qd, ... as (B, n) tensors.
"""

from __future__ import annotations

from pathlib import Path

import pytorch_kinematics as pk
import torch

from neurosmc.robot import dynamics
from neurosmc.robot.chain_model import ChainModel, chain_model_from_urdf, origin_transform, read_urdf

ASSETS = Path(__file__).resolve().parent.parent / "assets"


def asset_path(name: str) -> Path:
    """Path of a URDF shipped with neurosmc (``neurosmc/assets``)."""
    return ASSETS / name


def resolve_urdf(path: str | Path) -> Path:
    """An existing file path as is; otherwise a name of a shipped asset."""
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


class RigidBodyRobot:
    """A serial revolute arm: its parameters and the batched algorithms over them.

    Build with :meth:`from_urdf`. ``model`` (a :class:`ChainModel`) is immutable; methods are pure
    functions of it and of the state, differentiable by autograd.
    """

    def __init__(self, model: ChainModel, chain: pk.SerialChain, urdf_path: Path):
        self.model = model
        self.chain = chain
        self.urdf_path = urdf_path

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        dtype: torch.dtype = torch.float64,
        device: str | torch.device = "cpu",
        end_effector: str | None = None,
    ) -> RigidBodyRobot:
        """Read the chain from the URDF's root to ``end_effector`` (default: the deepest link)."""
        path = resolve_urdf(path)
        model = chain_model_from_urdf(path, end_effector)
        chain = _serial_chain(path, model.end_effector, dtype, device)
        return cls(model.to(dtype=dtype, device=device), chain, path)

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    @property
    def dtype(self) -> torch.dtype:
        return self.model.axis.dtype

    @property
    def device(self) -> torch.device:
        return self.model.axis.device

    def with_mass_scale(self, scale: torch.Tensor) -> RigidBodyRobot:
        """A robot whose links' masses and inertias are scaled per seed. scale: (B,)."""
        return RigidBodyRobot(self.model.with_mass_scale(scale), self.chain, self.urdf_path)

    def with_payload(self, payload_mass: torch.Tensor, position: torch.Tensor | None = None) -> RigidBodyRobot:
        """A robot whose last body carries a per-seed point mass. payload_mass: (B,)."""
        return RigidBodyRobot(self.model.with_payload(payload_mass, position), self.chain, self.urdf_path)

    # --- kinematics (pytorch-kinematics) -------------------------------------------------------
    def end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """q: (B, n) -> (B, 3) end-effector position in the world frame."""
        return self.chain.forward_kinematics(q).get_matrix()[:, :3, 3]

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
