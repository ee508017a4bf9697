"""NMEA 0183 depth sentences (pure functions).

References
----------
NMEA 0183 v3.01, sentences DBT (depth below transducer) and DPT (depth); talker ``SD`` (sounder).
"""

from __future__ import annotations

FEET_PER_M = 3.280839895
FATHOMS_PER_M = 0.546806649


def checksum(body: str) -> str:
    """Return the two-hex-digit XOR checksum of ``body`` (the text between ``$`` and ``*``)."""
    value = 0
    for char in body.encode("ascii"):
        value ^= char
    return f"{value:02X}"


def sentence(body: str) -> str:
    """Return ``$body*HH`` followed by CR LF."""
    return f"${body}*{checksum(body)}\r\n"


def dbt(depth_below_transducer_m: float) -> str:
    """Return a ``$SDDBT`` sentence for a depth below the transducer in metres (feet, metres, fathoms)."""
    d = max(0.0, depth_below_transducer_m)
    return sentence(f"SDDBT,{d * FEET_PER_M:.1f},f,{d:.2f},M,{d * FATHOMS_PER_M:.1f},F")


def dpt(depth_below_transducer_m: float, offset_m: float, max_range_m: float = 100.0) -> str:
    """Return a ``$SDDPT`` sentence.

    Parameters
    ----------
    depth_below_transducer_m
        Water depth below the transducer, in metres.
    offset_m
        Transducer offset in metres: positive is the distance from the transducer to the waterline,
        so depth + offset is the water depth.
    max_range_m
        The sounder's maximum range scale in metres.
    """
    d = max(0.0, depth_below_transducer_m)
    return sentence(f"SDDPT,{d:.2f},{offset_m:.2f},{max_range_m:.0f}")


def mtw(temperature_c: float) -> str:
    """Return a ``$SDMTW`` water-temperature sentence (a valid sentence the depth reader does not use)."""
    return sentence(f"SDMTW,{temperature_c:.1f},C")
