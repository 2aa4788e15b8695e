"""Frames: NED earth frame E, FRD body frame B, ZYX Euler angles (phi, theta, psi).

Pure helpers, compiled with numba so the models can call them.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True)
def R_BE(phi, theta, psi):
    """Rotation from body to earth frame, ``V^E = R_B^E V^B`` (eq. 1, eq. 3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = ct * cp
    R[0, 1] = sf * st * cp - cf * sp
    R[0, 2] = cf * st * cp + sf * sp
    R[1, 0] = ct * sp
    R[1, 1] = sf * st * sp + cf * cp
    R[1, 2] = cf * st * sp - sf * cp
    R[2, 0] = -st
    R[2, 1] = sf * ct
    R[2, 2] = cf * ct
    return R


@njit(cache=True)
def J_euler(phi, theta):
    """Body rates to Euler rates, ``(phi, theta, psi)' = J omega^B`` (eq. 2, eq. 4)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    J = np.empty((3, 3))
    J[0, 0] = 1.0
    J[0, 1] = sf * tt
    J[0, 2] = cf * tt
    J[1, 0] = 0.0
    J[1, 1] = cf
    J[1, 2] = -sf
    J[2, 0] = 0.0
    J[2, 1] = sf / ct
    J[2, 2] = cf / ct
    return J


@njit(cache=True)
def ssa(angle):
    """Smallest signed angle: ``angle`` wrapped to [-pi, pi)."""
    a = (angle + math.pi) % (2.0 * math.pi) - math.pi
    if a >= math.pi:  # just below -pi, the modulo rounds up to exactly 2 pi
        a -= 2.0 * math.pi
    return a


def euler_from_quaternion(q):
    """ZYX Euler angles (phi, theta, psi) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def quaternion_from_euler(phi, theta, psi):
    """Unit quaternion (w, x, y, z) of ZYX Euler angles, as MAVLink's ATTITUDE_QUATERNION."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)
