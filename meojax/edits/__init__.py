"""Edits of a motion."""

from .timewarp import apply_warp as apply_warp
from .timewarp import compose as compose
from .timewarp import frame_map as frame_map
from .timewarp import identity_warp as identity_warp
from .timewarp import pause as pause
from .timewarp import retime as retime
