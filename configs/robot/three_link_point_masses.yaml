# The paper's three-link rotary arm, links 2 and 3 as point masses at their far ends (the other reading).
defaults:
  - robot_schema
  - _self_

model:
  _target_: neurosmc.robot.RigidBodyRobot.from_urdf
  path: three_link_point_masses.urdf  # a shipped asset name or a path to any URDF
  end_effector: ee_link
friction:                      # eq. (41): f = sign(x) (k1 |x| + k2)
  _target_: neurosmc.robot.JointFriction
  # k1, k2: JointFriction's defaults; argument: velocity (physical) | position (eq. 41 as printed)
q0: ${paper:Q0}                # the paper's initial joint angles (neurosmc.paper: on the circle's start, the IK elbow branch)
