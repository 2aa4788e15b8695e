"""The one fixed-step integrator: classical 4th-order Runge–Kutta.

numba cannot cache a function that takes another jitted function as an argument, so each
model spells out its own four stages (``step_into`` in each model module) and shares the
stage states and the final weighted sum below, computed in place in the caller's work
array (rows ``k1, k2, k3, k4``), element by element as NumPy's array expressions did.
"""

from numba import njit


@njit(cache=True)
def stage_into(xs, x, k, h):
    """``xs = x + h k``: the state at which the next stage is evaluated."""
    for i in range(x.shape[0]):
        xs[i] = x[i] + h * k[i]


@njit(cache=True)
def combine_into(x_out, x, work, dt):
    """``x_out = x + dt/6 (k1 + 2 k2 + 2 k3 + k4)``, the RK4 update (``work[0:4]`` the
    stages; ``x_out`` may be ``x``)."""
    w = dt / 6.0
    k1, k2, k3, k4 = work[0], work[1], work[2], work[3]
    for i in range(x.shape[0]):
        x_out[i] = x[i] + w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
