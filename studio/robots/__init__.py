"""Robots: definitions (``robots/<name>/robot.yaml``), kinematics on pinocchio, IK, collision."""

from .ik import IKResult
from .model import Robot, load_robot, robot_names

__all__ = ["IKResult", "Robot", "load_robot", "robot_names"]
