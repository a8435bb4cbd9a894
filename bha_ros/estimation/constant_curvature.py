"""Constant-curvature forward kinematics: three bellows lengths per section -> plate poses.

Each section is taken as a circular arc (Webster & Jones 2010): its mean length, curvature
and bending plane follow from the three lengths (bha_ros.model.full.kinematics.
arc_from_lengths); its end plate is the arc's end frame, rotated about the axis normal to
the bending plane, with no twist. Section 2 starts at section 1's end plate. Frames and
units as the model: base frame, z along the undeformed arm, m, unit quaternions xyzw.
"""
from __future__ import annotations

import numpy as np

from bha_ros.model.full.kinematics import Arc, arc_from_lengths
from bha_ros.model.full.rotations import exp_so3, matrix_to_quaternion

SECTIONS = 2


def arc_end_frame(arc: Arc) -> tuple[np.ndarray, np.ndarray]:
    """(3,) position (m) and (3, 3) rotation of an arc's end, in the section's base frame."""
    k, length, phi = arc.curvature_1_m, arc.length_m, arc.plane_rad
    theta = k * length
    direction = np.array([np.cos(phi), np.sin(phi), 0.0])
    if k * length < 1e-9:
        # Straight, with the first-order sideways term so tiny bends stay continuous.
        position = np.array([0.0, 0.0, length]) + direction * 0.5 * k * length**2
    else:
        position = direction * (1.0 - np.cos(theta)) / k + np.array([0.0, 0.0, np.sin(theta) / k])
    rotation = exp_so3(theta * np.array([-np.sin(phi), np.cos(phi), 0.0]))
    return position, rotation


def section_arcs(lengths_m: np.ndarray, offsets_m: tuple[float, float]) -> list[Arc]:
    """The arc of each section from the six bellows lengths (s1_b1..s2_b3), m."""
    lengths = np.asarray(lengths_m, float).reshape(SECTIONS, 3)
    return [arc_from_lengths(lengths[s], offsets_m[s]) for s in range(SECTIONS)]


def plate_frames(arcs: list[Arc]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Position (m) and rotation of each section's end plate in the base frame."""
    position, rotation = np.zeros(3), np.eye(3)
    frames = []
    for arc in arcs:
        local_p, local_r = arc_end_frame(arc)
        position = position + rotation @ local_p
        rotation = rotation @ local_r
        frames.append((position.copy(), rotation.copy()))
    return frames


def plate_poses(lengths_m: np.ndarray, offsets_m: tuple[float, float]) -> np.ndarray:
    """(2, 7) plate poses x, y, z, qx, qy, qz, qw from the six bellows lengths, m."""
    frames = plate_frames(section_arcs(lengths_m, offsets_m))
    return np.array([np.concatenate([p, matrix_to_quaternion(r)]) for p, r in frames])
