"""amsim: a MAVLink SITL of the autonomous multi-environment robot (fly, drive, sail)."""

__version__ = "0.1.0"
