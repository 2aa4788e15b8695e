"""amgcs: the ground station of the amsim robot (a click CLI, mission files, live Rerun)."""
