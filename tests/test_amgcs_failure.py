"""``amgcs failure UNIT [KIND]`` (MAV_CMD_INJECT_FAILURE) against a real ``amsim run``: a part
broken and repaired as the vehicle's telemetry shows it, the refusals as one line and exit 1
(docs/failures.md). A step campaign's replay uses it (tests/test_campaign_kinds.py)."""

from __future__ import annotations

from tests.helpers.amgcs_cli import amgcs, fails, ok, poll_state


def test_gps_broken_and_repaired_and_the_refusals(fresh):
    assert poll_state(fresh, lambda s: s["gps_fix"] == "3D fix")["gps_fix"] == "3D fix"
    assert "failure GPS OFF (instance 0): accepted" in ok(amgcs("failure", "gps", sitl=fresh))
    assert poll_state(fresh, lambda s: s["gps_fix"] == "no fix")["gps_fix"] == "no fix"
    assert "failure GPS OK (instance 0): accepted" in ok(amgcs("failure", "GPS", "ok", sitl=fresh))
    assert poll_state(fresh, lambda s: s["gps_fix"] == "3D fix")["gps_fix"] == "3D fix"
    # a unit MAVLink has and this vehicle does not simulate; an instance it lacks
    assert "UNSUPPORTED" in fails(amgcs("failure", "servo", sitl=fresh))
    assert "DENIED" in fails(amgcs("failure", "motor", "off", "--instance", "9", sitl=fresh))
    ok(amgcs("param", "set", "SIM_FAIL_EN", "0", sitl=fresh))
    line = fails(amgcs("failure", "gps", sitl=fresh))
    assert "DENIED" in line and "SIM_FAIL_EN = 0" in line, line


def test_unknown_unit_or_kind_is_a_usage_error():
    for args in (("failure", "wings"), ("failure", "gps", "melted")):
        result = amgcs(*args)
        assert result.returncode == 2 and "Invalid value" in result.stderr, result.stderr
        assert "Traceback" not in result.stderr
