"""Simulated PixHawk boat and NMEA sonar, reachable only over MAVLink and serial.

Public runtime API: ``Simulator(SimConfig(...))`` started with ``start()`` or as a context manager,
``Simulator.boats`` (endpoints), ``Simulator.inject("steering=2.0@120")`` and ``Simulator.state(n)``.
See ``docs/sitl.md``.
"""

from .exceptions import SitlError as SitlError
from .exceptions import SpecError as SpecError
from .faults import Fault as Fault
from .faults import parse_fault as parse_fault
from .geo import LonLat as LonLat
from .link import parse_endpoint as parse_endpoint
from .simulator import BoatInfo as BoatInfo
from .simulator import SimConfig as SimConfig
from .simulator import Simulator as Simulator
