"""Flotilla planner: geometry, Dubins paths, decomposition, passes, tour, routes.

Used by the shore station and by the boats; imports neither.
"""

from .area import load_area as load_area
from .area import make_area as make_area
from .dubins import path_length as path_length
from .dubins import path_lengths as path_lengths
from .exceptions import FlotillaError as FlotillaError
from .exceptions import GeometryError as GeometryError
from .exceptions import InputError as InputError
from .exceptions import PlanningError as PlanningError
from .exceptions import StartPoseError as StartPoseError
from .plan import Plan as Plan
from .plan import PlanParams as PlanParams
from .plan import plan_coverage as plan_coverage
from .tour import Tour as Tour
from .tour import TourParams as TourParams
from .tour import solve_tour as solve_tour
from .types import Area as Area
from .types import Boat as Boat
from .types import Pass as Pass
from .types import Pose as Pose
