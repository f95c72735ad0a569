"""pymavlink against `ndscd up`: the parameter download, set/echo/refusal, persistence."""

import math
import re

import pytest

from helpers import wall_for
from ndsc_tools.mav import mavlink

# Names the issue requires (PX4's where PX4 has the meaning) and QGC reads at connect.
REQUIRED_PARAMS = [
    "MIS_TAKEOFF_ALT",
    "RTL_RETURN_ALT",
    "NAV_LOITER_RAD",
    "NAV_ACC_RAD",
    "FW_AIRSPD_TRIM",
    "FW_AIRSPD_MIN",
    "FW_AIRSPD_MAX",
    "COM_DL_LOSS_T",
    "NAV_DLL_ACT",
    "SYS_AUTOSTART",
    "SYS_AUTOCONFIG",
    "COM_FLTMODE1",
    "COM_FLTMODE2",
    "COM_FLTMODE3",
    "COM_FLTMODE4",
    "COM_FLTMODE5",
    "COM_FLTMODE6",
]


@pytest.mark.timeout(60)
def test_parameter_download_is_complete(flying):
    v = flying
    dl = v.download_params(wall_s=30.0)
    assert dl.count is not None, "no PARAM_VALUE after PARAM_REQUEST_LIST"
    assert dl.count > len(REQUIRED_PARAMS)
    assert dl.counts_seen == {dl.count}, f"param_count changed during the list: {dl.counts_seen}"
    assert not dl.bad_index, f"param_index outside 0..count-1: {dl.bad_index[:10]}"
    assert not dl.duplicates, f"indices sent twice in one list: {dl.duplicates[:10]}"
    assert dl.complete(), f"missing indices after the list and re-requests: {dl.missing()[:20]}"
    # On loopback the list alone must deliver every index (QGC re-requests only what was lost).
    assert dl.rerequested == 0, f"{dl.rerequested} indices had to be re-requested"
    names = [n for (n, _, _) in dl.by_index.values()]
    assert len(set(names)) == len(names), "one name at several indices"
    for n in names:
        assert 1 <= len(n) <= 16 and re.fullmatch(r"[A-Z0-9_]+", n), repr(n)
    vals = dl.values()
    for n in REQUIRED_PARAMS:
        assert n in vals, f"{n} missing from the parameter list"
    assert any(n.startswith("NDSC_") for n in names), "no NDSC_ gains"
    # Bytewise encoding: an INT32 travels as its bytes. MAV_SYS_ID is 1 (the heartbeat's sysid);
    # a cast float would decode as 1065353216.
    assert vals["MAV_SYS_ID"] == (1, mavlink.MAV_PARAM_TYPE_INT32), vals.get("MAV_SYS_ID")
    auto, auto_t = vals["SYS_AUTOSTART"]
    assert auto_t == mavlink.MAV_PARAM_TYPE_INT32 and auto > 0, vals["SYS_AUTOSTART"]
    for n in ("NAV_ACC_RAD", "NAV_LOITER_RAD", "FW_AIRSPD_TRIM"):
        val, t = vals[n]
        assert t == mavlink.MAV_PARAM_TYPE_REAL32 and math.isfinite(val) and val > 0, (n, val, t)
    # Read by name and by index agree with the list.
    assert v.read_param("NAV_ACC_RAD") == vals["NAV_ACC_RAD"]


@pytest.mark.timeout(60)
def test_parameter_set_echo_and_refusal(flying):
    v = flying
    real = mavlink.MAV_PARAM_TYPE_REAL32
    int32 = mavlink.MAV_PARAM_TYPE_INT32

    old_k = v.read_param("NDSC_POS_K")
    assert old_k is not None and old_k[1] == real, old_k
    new_k = 1.75 if old_k[0] != 1.75 else 1.5
    echo = v.set_param("NDSC_POS_K", new_k, real, wall_s=1.0)  # QGC: echo within 1 s
    assert echo == (new_k, real), f"echo {echo}, want {(new_k, real)}"
    assert v.read_param("NDSC_POS_K") == (new_k, real)

    # An even exponent numerator is refused: the old value echoed, a STATUSTEXT saying why.
    old_p = v.read_param("NDSC_POS_P")
    assert old_p is not None and old_p[1] == int32, old_p
    assert old_p[0] % 2 == 1
    n_texts = len(v.statustexts)
    echo = v.set_param("NDSC_POS_P", old_p[0] + 1, int32, wall_s=1.0)
    assert echo == old_p, f"refused set echoed {echo}, want the old {old_p}"
    st = v.wait(lambda m: len(v.statustexts) > n_texts, wall_s=3.0)
    texts = [t for (_, t) in v.statustexts[n_texts:]]
    assert st is not None or texts, "no STATUSTEXT after a refused PARAM_SET"
    assert any("NDSC_POS_P" in t and "odd" in t.lower() for t in texts), texts
    assert v.read_param("NDSC_POS_P") == old_p

    # Out of range and non-finite floats too.
    for bad in (-1.0, float("inf"), float("nan")):
        echo = v.set_param("NDSC_POS_K", bad, real, wall_s=1.0)
        assert echo == (new_k, real), f"NDSC_POS_K={bad} echoed {echo}"

    # A read-only parameter keeps its value.
    sysid = v.read_param("MAV_SYS_ID")
    assert v.set_param("MAV_SYS_ID", 42, int32, wall_s=1.0) == sysid


@pytest.mark.timeout(90)
def test_parameter_persists_across_restart(ndscd_factory, vehicle_factory, tmp_path):
    state = tmp_path / "shared-state"
    real = mavlink.MAV_PARAM_TYPE_REAL32

    v1 = vehicle_factory()
    d1 = ndscd_factory(v1.local_port(), state_dir=state)
    assert v1.wait_heartbeat() is not None
    before = v1.read_param("NAV_LOITER_RAD")
    assert before is not None
    want = 650.0 if before[0] != 650.0 else 700.0
    assert v1.set_param("NAV_LOITER_RAD", want, real) == (want, real)
    rc = d1.stop()
    assert rc is not None

    v2 = vehicle_factory()
    ndscd_factory(v2.local_port(), state_dir=state)
    assert v2.wait_heartbeat() is not None
    assert v2.read_param("NAV_LOITER_RAD") == (want, real), "value lost across the restart"
    dl = v2.download_params()
    assert dl.values()["NAV_LOITER_RAD"] == (want, real)

    # A fresh state dir starts from the default again.
    v3 = vehicle_factory()
    ndscd_factory(v3.local_port())
    assert v3.wait_heartbeat() is not None
    assert v3.read_param("NAV_LOITER_RAD") == before


@pytest.mark.timeout(120)
def test_parameter_change_takes_effect_in_flight(flying):
    """FW_AIRSPD_TRIM is the loiter's airspeed: a new value is flown."""
    v = flying
    real = mavlink.MAV_PARAM_TYPE_REAL32
    lo = v.read_param("FW_AIRSPD_MIN")[0]
    trim = v.read_param("FW_AIRSPD_TRIM")[0]
    want = max(lo + 5.0, trim - 8.0)
    ack = v.set_mode_px4(4, 3)  # AUTO.LOITER
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.set_param("FW_AIRSPD_TRIM", want, real) == (want, real)
    speeds = []  # (vehicle time [s], airspeed [m/s])

    def on(m):
        if m.get_type() == "VFR_HUD" and v.sim_ms is not None:
            speeds.append((v.sim_ms / 1000.0, m.airspeed))
            t_end = speeds[-1][0]
            last = [a for (t, a) in speeds if t >= t_end - 5.0]
            # Settled: 5 s of vehicle time within 1 m/s of the new trim.
            return t_end - speeds[0][0] >= 5.0 and all(abs(a - want) < 1.0 for a in last)
        return False

    budget = 90.0
    got = v.wait(on, wall_s=wall_for(budget), sim_s=budget)
    assert got is not None, f"airspeed {speeds[-3:]} after {budget} s, want {want} (was {trim})"
