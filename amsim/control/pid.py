"""The PID element of every loop, with conditional-integration anti-windup."""

from numba import njit


@njit(cache=True)
def clip(v, lo, hi):
    """``v`` limited to ``[lo, hi]``."""
    return min(max(v, lo), hi)


@njit(cache=True)
def pid(error, error_rate, integral, kp, ki, kd, lo, hi, dt):
    """One PID update; returns ``(output in [lo, hi], new integral)``.

    The integral (of ``error``, in error units x s) only grows while the output is not
    saturated in the direction it would push (conditional integration), so a loop that
    sits on its limit does not wind up. With ``ki = kd = 0`` this is the paper's P loop.
    """
    new_integral = integral + error * dt
    out = kp * error + ki * new_integral + kd * error_rate
    if ki != 0.0 and ((out > hi and error > 0.0) or (out < lo and error < 0.0)):
        new_integral = integral
        out = kp * error + ki * integral + kd * error_rate
    if ki == 0.0:
        new_integral = 0.0
    return clip(out, lo, hi), new_integral
