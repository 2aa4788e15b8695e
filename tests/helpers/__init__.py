"""What the tests share: the vehicle process (:mod:`.sitl`), a pymavlink connection's
``connect``/``wait_for``/``command`` (:mod:`.mav`), the one test ground station
(:class:`.gcs.Gcs`), sample mission lists, the lossy proxy and rig, the in-process bench,
``amgcs`` as a subprocess, the Rerun file reader, the accuracy loops. No test imports
another test module, nor anything under benchmarks/.
"""

import os

# pymavlink's mavutil picks its dialect module at import: MAVLink 2 (v20), like the vehicle
os.environ.setdefault("MAVLINK20", "1")
