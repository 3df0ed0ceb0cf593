"""Forward and inverse kinematics on a static skeleton."""

from .fk import forward_kinematics as forward_kinematics
from .fk import forward_kinematics_matrices as forward_kinematics_matrices
from .fk import joint_positions as joint_positions
