"""Physics of the robot, one module per environment, each a pure ``f(t, x, u, p) -> xdot``.

- :mod:`amsim.physics.frames` — rotation ``R_B^E`` and Euler-rate matrix ``J`` (eq. 3–5)
- :mod:`amsim.physics.air` — quadrotor, Newton–Euler with rotor forces (eq. 6–14)
- :mod:`amsim.physics.ground` — differential drive (eq. 15–18)
- :mod:`amsim.physics.water` — 3-DOF Fossen surface vessel (eq. 19–36)

Every model integrates with the same fixed-step classical RK4 (:mod:`amsim.physics.rk4`)
and is compiled with numba (``cache=True``); the same inputs give bit-identical results.
"""
