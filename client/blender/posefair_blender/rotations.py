"""Euler angles of Blender's six rotation orders to quaternions and back, for F-curves.

Blender's Euler order 'XYZ' applies X first: R = Rz Ry Rx (as mathutils.Euler.to_matrix), so
the quaternion is qz * qy * qx. Back to Euler, each frame takes the triple nearest the frame
before it (mathutils' compatible Euler), so the written curves stay continuous.
"""
import numpy as np

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _multiply(a, b):
    """Hamilton products of (n, 4) quaternions, w first."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=1)


def euler_to_quaternion(angles, order):
    """(n, 3) angles in radians, columns x, y, z, in Blender's `order` ('XYZ', 'ZXY', ...):
    (n, 4) unit quaternions, w first."""
    angles = np.asarray(angles, dtype=np.float64)
    q = None
    for axis in order:  # the first letter turns first, so it is the rightmost factor
        k = _AXES[axis]
        half = angles[:, k] / 2
        factor = np.zeros((angles.shape[0], 4))
        factor[:, 0] = np.cos(half)
        factor[:, 1 + k] = np.sin(half)
        q = factor if q is None else _multiply(factor, q)
    return q


def quaternion_to_euler(quaternions, order, first):
    """(n, 4) quaternions (w first) as (n, 3) Euler angles in `order`, each frame's triple the
    one nearest the previous frame's, the first nearest `first` (the curves' own first value)."""
    from mathutils import Euler, Quaternion  # Blender's own, where the add-on runs

    out = np.empty((len(quaternions), 3))
    previous = Euler(tuple(first), order)
    for i, q in enumerate(quaternions):
        previous = Quaternion(tuple(q)).to_euler(order, previous)
        out[i] = tuple(previous)
    return out
