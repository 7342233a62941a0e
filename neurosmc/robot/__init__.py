"""Robot models: URDF parameters, pytorch-kinematics kinematics, batched dynamics, friction."""

from neurosmc.robot.chain_model import ChainModel, chain_model_from_urdf
from neurosmc.robot.friction import JointFriction
from neurosmc.robot.rigid_body_robot import RigidBodyRobot, asset_path, resolve_urdf

__all__ = ["ChainModel", "JointFriction", "RigidBodyRobot", "asset_path", "chain_model_from_urdf", "resolve_urdf"]
