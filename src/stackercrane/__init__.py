"""stackercrane: multi-body dynamics of single-mast stacker cranes.

Implements and extends Hajdu & Gáspár, "Multi-body modelling of single-mast
stacker cranes": a mast of rigid elements joined by spiral-spring hinges on a
travelling bottom frame, its modes, Rayleigh damping, linear models for control
design and time simulation.  SI units throughout.

Examples
--------
>>> from stackercrane import Crane
>>> model = Crane().model(load_position=22.0)
>>> modes = model.modes()
>>> modes.frequencies_hz[0]
np.float64(0.0)
"""

from .cases import Case, paper_case
from .damping import RayleighDamping, RayleighFit, fit_rayleigh
from .frequency import FrequencyResponse, frequency_response, static_gain
from .modal import Modes
from .multibody import MultiBodyModel
from .parameters import (
    BottomFrame,
    Crane,
    DampingSpec,
    HoistUnit,
    LiftingCarriage,
    MastSection,
    Material,
    TopGuideFrame,
)
from .reduction import (
    ErrorCurve,
    ReducedModel,
    balanced_truncation,
    error_vs_order,
    modal_truncation,
    smallest_order,
)
from .simulation import SimulationResult, simulate
from .statespace import CraneStateSpace, state_space
from .validation import ParameterError

__version__ = "0.1.0"

__all__ = [
    "BottomFrame",
    "Case",
    "Crane",
    "CraneStateSpace",
    "DampingSpec",
    "ErrorCurve",
    "FrequencyResponse",
    "HoistUnit",
    "LiftingCarriage",
    "MastSection",
    "Material",
    "Modes",
    "MultiBodyModel",
    "ParameterError",
    "RayleighDamping",
    "RayleighFit",
    "ReducedModel",
    "SimulationResult",
    "TopGuideFrame",
    "balanced_truncation",
    "error_vs_order",
    "fit_rayleigh",
    "frequency_response",
    "modal_truncation",
    "paper_case",
    "simulate",
    "smallest_order",
    "state_space",
    "static_gain",
]
