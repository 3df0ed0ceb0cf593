"""Quality measures on joint positions, and the fidelity checks of every MEO statement."""

from .fidelity import Check as Check
from .fidelity import fidelity_checks as fidelity_checks
