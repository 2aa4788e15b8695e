"""The one fixed-step integrator: classical 4th-order Runge–Kutta.

numba cannot cache a function that takes another jitted function as an argument, so each
model spells out its own four stages (``step`` in each model module) and shares the final
weighted sum below.
"""

from numba import njit


@njit(cache=True)
def combine(x, k1, k2, k3, k4, dt):
    """``x + dt/6 (k1 + 2 k2 + 2 k3 + k4)``, the RK4 update."""
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
