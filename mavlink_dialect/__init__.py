"""The MAVLink contract shared by plant, firmware_sim and gcs.

``mavlink_dialect.mavlink`` is the pymavlink module generated from
``airship.xml`` (common.xml plus the airship messages); ``transport`` opens
links by URL (``inproc:``, ``udpin:``, ``udpout:``, ``serial:``).
"""

from mavlink_dialect.bindings import DIALECT_NAME, XML_PATH, load

mavlink = load()

#: The HIL_SENSOR acceleration convention both ends of the HIL boundary use: the plant sends the
#: FRD specific force zacc = -(HIL_GRAVITY_MPS2 + a_up), the firmware recovers a_up = -zacc - HIL_GRAVITY_MPS2.
HIL_GRAVITY_MPS2 = 9.80665

__all__ = ["DIALECT_NAME", "HIL_GRAVITY_MPS2", "XML_PATH", "load", "mavlink"]
