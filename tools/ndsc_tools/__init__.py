"""Client-side helpers for ndscd (or any PX4-dialect vehicle): the shared library of the example
scripts in tools/examples and of the end-to-end tests in tests/e2e.

    mav            pymavlink: a Vehicle with bounded waits on the vehicle's clock, parameters
                   (PX4's bytewise encoding), the mission protocol, PX4 custom modes
    wpl            QGC WPL 110 mission files, read and written with pymavlink.mavwp
    geo            the one geodesy model (local tangent plane on the mean sphere)
    mavsdk_client  MAVSDK-Python 4.x: the plugins of a system, bounded subscription waits,
                   a mission plan ahead of the aircraft

Install into the project's venv with `pip install -e .` from the repository root (tools/venv.sh
does it).
"""

import os

# MAVLink 2 on the way out too (MISSION_ITEM_INT's mission_type and other extensions need it).
# pymavlink picks its message classes from this variable when mavutil is first imported, while
# mavwp builds messages by what the variable says when it is called: so that both agree even
# when pymavlink was imported before this package, the (default) dialect is loaded again in its
# MAVLink 2 form in that case.
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
    mavutil.set_dialect(mavutil.current_dialect)
