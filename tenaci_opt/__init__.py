"""tenaci-opt: trajectory planning for the ROBOTIS OpenMANIPULATOR-X."""

from .arm import HOME_POSE, Arm
from .errors import TenaciError

__all__ = ["Arm", "HOME_POSE", "TenaciError"]
