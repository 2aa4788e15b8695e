"""The paper's nested P/PD loops (eq. 37–48), one module per environment.

- :mod:`amsim.control.pid` — the PID element every loop is made of (anti-windup)
- :mod:`amsim.control.fly` — altitude, attitude, x/y position through pitch/roll (eq. 37–44)
- :mod:`amsim.control.drive` — throttle and heading of the rover (eq. 45–46)
- :mod:`amsim.control.sail` — surge and heading of the vessel (eq. 47–48)

Each controller is a pure compiled function ``(state, target, ctrl_state, gains, limits,
model params, dt) -> (actuator commands, new ctrl_state, debug)``.
"""
