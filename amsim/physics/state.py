"""Named places in the unified state vector, instead of raw indices.

The unified state is the flying model's 16-vector (``amsim.physics.air``, eq. 5):

====  =============================  =======================
idx   component                      name
====  =============================  =======================
0-2   NED position (m)               ``N``, ``E``, ``D``, ``POS``
3-5   Euler angles (rad)             ``ROLL``, ``PITCH``, ``YAW``, ``ATT``, ``TILT`` (3-4)
6-8   body velocity (m/s)            ``U``, ``V``, ``W``, ``VEL_B``
9-11  body rates (rad/s)             ``P``, ``Q``, ``R``, ``RATES``
12-15 rotor speeds (rad/s)           ``ROTORS``
====  =============================  =======================

``MOTION`` (6-11) is every velocity and rate, ``STILL`` (6-15) those plus the rotors: what
is zeroed when the robot stops. The rover model moves ``GROUND_STATE`` = (n, e, psi)
(eq. 18), the vessel ``WATER_STATE`` = (n, e, psi, u, v, r) (eq. 36); :func:`ground_of`,
:func:`water_of` pack them out of the 16-vector.

The integer constants are plain module-level ints, so compiled (numba) code may use them
too; the slices are for Python code.
"""

from __future__ import annotations

import numpy as np

N, E, D = 0, 1, 2
ROLL, PITCH, YAW = 3, 4, 5
U, V, W = 6, 7, 8
P, Q, R = 9, 10, 11
ROTOR0 = 12
N_STATE = 16

POS = slice(N, D + 1)
ATT = slice(ROLL, YAW + 1)
TILT = slice(ROLL, PITCH + 1)
VEL_B = slice(U, W + 1)
RATES = slice(P, R + 1)
ROTORS = slice(ROTOR0, N_STATE)
MOTION = slice(U, R + 1)
STILL = slice(U, N_STATE)

GROUND_STATE = (N, E, YAW)
WATER_STATE = (N, E, YAW, U, V, R)


_GROUND_IDX = np.array(GROUND_STATE)  # for fancy indexing (read-only constants)
_WATER_IDX = np.array(WATER_STATE)
_GROUND_IDX.flags.writeable = _WATER_IDX.flags.writeable = False


def ground_of(x: np.ndarray) -> np.ndarray:
    """The rover model's state (n, e, psi) of the 16-vector ``x`` (a new array)."""
    return np.asarray(x, dtype=float)[_GROUND_IDX]


def water_of(x: np.ndarray) -> np.ndarray:
    """The vessel model's state (n, e, psi, u, v, r) of the 16-vector ``x`` (a new array)."""
    return np.asarray(x, dtype=float)[_WATER_IDX]
