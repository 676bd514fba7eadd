"""Manipulator models: the abstract interface and the paper's two-link arm."""

from tvsmc.plants.base import Manipulator
from tvsmc.plants.two_link import TwoLinkArm

__all__ = ["Manipulator", "TwoLinkArm"]
