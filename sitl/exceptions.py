"""Errors raised by the SITL.

Exception tree::

    SitlError (Exception)
    ├── SpecError (SitlError, ValueError)        bad CLI/runtime specification text
    │   ├── FaultSpecError                       a --fault string that does not parse
    │   ├── EndpointError                        a --mavlink endpoint that does not parse
    │   └── BathymetryError                      a --bathymetry value that does not parse
    ├── LinkError (SitlError, OSError)           a socket or pty could not be opened
    └── StateFileError (SitlError, ValueError)   a --state-dir file that cannot be read

The CLI catches ``SitlError`` once; ``SpecError`` maps to exit code 2 (bad input), anything else to 1.
"""

from __future__ import annotations


class SitlError(Exception):
    """Base class of every error the SITL raises on purpose."""


class SpecError(SitlError, ValueError):
    """A textual specification given on the command line or at run time is invalid."""


class FaultSpecError(SpecError):
    """A fault specification such as ``steering=2.0@120`` does not parse."""


class EndpointError(SpecError):
    """A MAVLink endpoint such as ``udpin:127.0.0.1:14550`` does not parse."""


class BathymetryError(SpecError):
    """A bathymetry specification or grid file is invalid."""


class LinkError(SitlError, OSError):
    """A MAVLink or sonar endpoint could not be opened."""


class StateFileError(SitlError, ValueError):
    """A persisted vehicle state file is unreadable or from a newer version."""
