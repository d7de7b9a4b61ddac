"""The MAVLink contract shared by plant, firmware_sim and gcs.

``mavlink_dialect.mavlink`` is the pymavlink module generated from
``airship.xml`` (common.xml plus the airship messages); ``transport`` opens
links by URL (``inproc:``, ``udpin:``, ``udpout:``, ``serial:``).
"""

from mavlink_dialect.bindings import DIALECT_NAME, XML_PATH, load

mavlink = load()

from mavlink_dialect.contract import HIL_GRAVITY_MPS2  # noqa: E402  (defined with the rest of the contract)

__all__ = ["DIALECT_NAME", "HIL_GRAVITY_MPS2", "XML_PATH", "load", "mavlink"]
