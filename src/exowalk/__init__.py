"""exowalk: DCM walking planning and adaptive repetitive control for walking exoskeletons.

Data flows one way (see docs/architecture.md):
``config -> planning -> reference -> (controller <-> plant) -> log -> analysis -> report``.
"""

from exowalk.joints import JOINTS, N_JOINTS

__all__ = ["JOINTS", "N_JOINTS", "__version__"]
__version__ = "0.1.0"
