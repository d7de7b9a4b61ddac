"""Vehicle side of the ground link: identity, telemetry streams, PARAM,
COMMAND, mission and signing services behind one :class:`GroundLink` per GCS URL."""

from firmware_sim.services.link import GroundLink
from mavlink_dialect.signing_key import SigningKeyError, load_signing_key

__all__ = ["GroundLink", "SigningKeyError", "load_signing_key"]
