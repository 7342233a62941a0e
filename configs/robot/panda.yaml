# The Franka Emika Panda from the example-robot-data package (pip install 'neurosmc[robots]'):
# its seven arm joints; the hand and its fingers (held closed) welded to the flange; the tool
# centre point as end effector.
defaults:
  - robot_schema
  - _self_

model:
  _target_: neurosmc.robot.RigidBodyRobot.from_urdf
  path: example-robot-data:panda_description/urdf/panda.urdf
  end_effector: panda_hand_tcp
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
friction:                      # eq. (41) with the URDF's own joint dynamics: damping 0.003 N m s/rad, friction 0
  _target_: neurosmc.robot.JointFriction
  k1: 0.003
  k2: 0.0
  # argument: velocity (JointFriction's default)
# on the slanted circle's start (found by damped least squares from the ready pose
# [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4]); redundant: the circle is resolved nearest this configuration
q0: [0.338561, 0.056043, 0.309852, -1.299625, 0.030716, 2.500311, 0.785398]
