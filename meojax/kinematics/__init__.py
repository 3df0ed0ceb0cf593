"""Forward and inverse kinematics on a static skeleton."""

from .fk import forward_kinematics as forward_kinematics
from .fk import forward_kinematics_matrices as forward_kinematics_matrices
from .fk import joint_positions as joint_positions
from .iterative import IKTargets as IKTargets
from .iterative import ik_targets as ik_targets
from .iterative import merge_targets as merge_targets
from .iterative import pin_targets as pin_targets
from .iterative import solve_ik as solve_ik
from .reference import motion_positions as motion_positions
from .two_bone import LEFT_ARM as LEFT_ARM
from .two_bone import LEFT_LEG as LEFT_LEG
from .two_bone import RIGHT_ARM as RIGHT_ARM
from .two_bone import RIGHT_LEG as RIGHT_LEG
from .two_bone import chain_values as chain_values
from .two_bone import limb_reach as limb_reach
from .two_bone import plant_legs as plant_legs
from .two_bone import reach_with_end as reach_with_end
from .two_bone import two_bone_ik as two_bone_ik
from .two_bone import two_bone_ik_limbs as two_bone_ik_limbs
