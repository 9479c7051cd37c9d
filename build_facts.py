"""What both FMU builds (:mod:`build_fmu`, the pythonfmu FMUs, and :mod:`build_native`, the
native FMU) share: the airfoil's stated default U and the model description's GUID as its digest.

Both builds import this module; neither imports the other's facts (build_fmu drives
build_native, never the reverse).
"""

from __future__ import annotations

import hashlib
import re
import uuid

__all__ = ["DEFAULT_U", "DEFAULT_U_FRACTION", "stable_guid"]

#: The airfoil FMUs' default U, stated: 0.3 U_L of the default model (U_L = 6.2859
#: from its ROM root locus) rounded to 4 digits, so that no build pins digits of U_L that
#: another CPU or BLAS computes differently. build_fmu checks it against the U_L it computes.
DEFAULT_U = 1.886
DEFAULT_U_FRACTION = 0.3

_GUID_RE = re.compile(rb'(<fmiModelDescription\b[^>]*?\bguid=")([^"]*)(")', re.S)
_DATE_RE = re.compile(rb'\bgenerationDateAndTime="[^"]*"')


def stable_guid(md_xml: bytes) -> tuple[bytes, str]:
    """(the model description with its GUID replaced, the GUID): a UUID from the SHA-256 of the
    model description without its GUID and generation date, so that the same model description
    always gets the same GUID and any change to it a new one."""
    content = _DATE_RE.sub(b"", _GUID_RE.sub(rb"\1\3", md_xml, count=1))
    guid = str(uuid.UUID(bytes=hashlib.sha256(content).digest()[:16], version=5))
    return _GUID_RE.sub(lambda m: m.group(1) + guid.encode() + m.group(3), md_xml, count=1), guid
