"""Robots: definitions (``robots/<name>/robot.yaml``), kinematics on pinocchio, IK, collision."""

from .build import load_named_robot, load_robot, robot_names, unavailable
from .ik import IKResult
from .model import Robot

__all__ = ["IKResult", "Robot", "load_named_robot", "load_robot", "robot_names", "unavailable"]
