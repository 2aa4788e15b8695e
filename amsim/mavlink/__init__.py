"""MAVLink side of the vehicle: codec, links and the protocol servers.

Only :mod:`amsim.mavlink.dialect` imports pymavlink; every other module takes its
constants and message classes from there.  The protocol servers (missions,
parameters, commands, stream rates, modes) are pure state machines without I/O:
they take decoded messages and a time ``now_s`` and return messages to send.
"""
