"""Motion I/O: BVH (any humanoid rig, retargeted), AMASS and meojax .npz, DeepMimic clips."""

from .formats import load as load
from .formats import load_with_report as load_with_report
from .formats import save as save
from .rig import save_onto as save_onto
from .retarget import RetargetReport as RetargetReport
