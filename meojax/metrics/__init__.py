"""Quality measures on joint positions, the in-betweening figures (L2P, L2Q, NPSS), and the
fidelity checks of every MEO statement."""

from .fidelity import Check as Check
from .fidelity import fidelity_checks as fidelity_checks
from .contact import foot_skate as foot_skate
from .geometric import FEATURE_NAMES as FEATURE_NAMES
from .geometric import GEOMETRIC_FEATURES as GEOMETRIC_FEATURES
from .geometric import fid_g as fid_g
from .geometric import geometric_feature_frames as geometric_feature_frames
from .geometric import geometric_features as geometric_features
from .inbetween import l2p as l2p
from .inbetween import l2q as l2q
from .inbetween import npss as npss
from .inbetween import sign_continuous as sign_continuous
from .kinetic import KINETIC_FEATURE_NAMES as KINETIC_FEATURE_NAMES
from .kinetic import fid_k as fid_k
from .kinetic import kinetic_features as kinetic_features
from .positions import g_mpjpe as g_mpjpe
from .positions import jerk as jerk
from .positions import kabsch as kabsch
from .positions import keyframe_error as keyframe_error
