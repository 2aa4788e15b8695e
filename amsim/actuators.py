"""The eight actuators A–H of Table 1 and Fig. 2, and which environment moves which.

- A, B, C, D: brushless rotors (air): front-left, front-right, rear-right, rear-left;
- E, F: rear-left and rear-right wheel motors (ground);
- G, H: port and starboard pumps (water).

In each environment only its own actuators move (the paper: "every environment's
actuators are active when the other actuators are not"). Outputs are normalised —
rotors and pumps 0..1 (speed or thrust over its maximum), wheels -1..1 — and mapped to
servo pulse widths for SERVO_OUTPUT_RAW: 1000–2000 us for rotors and pumps (1000 = off),
1000–2000 us centred on 1500 us for the reversible wheel motors.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum

import numpy as np

from amsim.params import Params

NAMES = ("A", "B", "C", "D", "E", "F", "G", "H")


class Environment(IntEnum):
    """Where the robot is, which decides its model, controller and actuators."""

    GROUND = 0
    AIR = 1
    WATER = 2


#: indices into the A–H vector of the actuators each environment drives (Table 1)
ACTIVE: dict[Environment, tuple[int, ...]] = {
    Environment.AIR: (0, 1, 2, 3),
    Environment.GROUND: (4, 5),
    Environment.WATER: (6, 7),
}


def normalised(env: Environment, commands: Sequence[float], params: Params) -> np.ndarray:
    """The A–H vector (8) for ``env``'s own ``commands``; every other actuator is 0.

    ``commands`` are rotor speeds (rad/s, 4) in the air, wheel speeds (rad/s, 2: left,
    right) on the ground, pump thrusts (N, 2: port, starboard) on water: floats (a list from
    ``tolist()`` on the plant's hot path) or an array, divided one by one (the same bits).
    """
    out = np.zeros(8)
    if env is Environment.AIR:
        scale = params.air.rotor_speed_max_rad_s
    elif env is Environment.GROUND:
        scale = params.ground.wheel_speed_max_rad_s
    else:
        scale = params.water.pump_thrust_max_N
    first = ACTIVE[env][0]
    for i, c in enumerate(commands):
        out[first + i] = c / scale
    return out


def pwm_us(norm: np.ndarray) -> list[int]:
    """Servo pulse widths (us) of a normalised A–H vector, for SERVO_OUTPUT_RAW."""
    out = []
    for i, v in enumerate(norm):
        c = float(v)
        c = c if c < 1.0 else 1.0  # min(1.0, c), NaN included, without the call (telemetry, log)
        if i == 4 or i == 5:  # reversible wheel motors
            out.append(round(1500 + 500 * (c if c > -1.0 else -1.0)))  # max(-1.0, c)
        else:
            out.append(round(1000 + 1000 * (c if c > 0.0 else 0.0)))  # max(0.0, c)
    return out
