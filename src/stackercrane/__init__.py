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

from importlib import import_module
from typing import TYPE_CHECKING

from .core.heights import default_heights, paper_heights
from .core.limits import Limits
from .core.tables import NonFiniteResultError
from .core.validation import ParameterError, ParameterTypeError
from .crane.damping import RayleighDamping, RayleighFit, fit_rayleigh
from .crane.modal import LoadPositionSweep, Modes, load_position_sweep
from .crane.multibody import MultiBodyModel
from .crane.parameters import (
    BottomFrame,
    Crane,
    DampingSpec,
    HoistUnit,
    LiftingCarriage,
    MastSection,
    Material,
    TopGuideFrame,
)

# The linear-model and simulation layers pull in larger parts of SciPy; they
# are imported on first use so that ``import stackercrane`` stays quick.
_LAZY = {
    "load_optimise": "studies.optimise",
    "optimise": "studies.optimise",
    "load_sensitivity": "studies.sensitivity",
    "sensitivity": "studies.sensitivity",
    "Case": "studies.cases",
    "paper_case": "studies.cases",
    "FrequencyResponse": "linear.frequency",
    "frequency_response": "linear.frequency",
    "static_gain": "linear.frequency",
    "ErrorCurve": "linear.reduction",
    "ReducedModel": "linear.reduction",
    "balanced_truncation": "linear.reduction",
    "error_vs_order": "linear.reduction",
    "modal_truncation": "linear.reduction",
    "smallest_order": "linear.reduction",
    "SimulationResult": "response.simulation",
    "simulate": "response.simulation",
    "CraneStateSpace": "linear.statespace",
    "state_space": "linear.statespace",
    # the drive: sampled control, estimation, streams, noise of a given spectrum
    "DiscreteCascade": "control.sampled",
    "DiscreteSystem": "control.sampled",
    "discrete_lqg": "control.sampled",
    "discretise": "control.sampled",
    "sampled_loop": "control.sampled",
    "scheduled_lqg": "control.sampled",
    "discrete_kalman": "control.estimation",
    "kalman_schedule": "control.estimation",
    "StreamingShaper": "control.streaming",
    "shaper_table": "control.streaming",
    "NoiseSpectrum": "control.noise",
    # the mast's fatigue under a rack's duty
    "RackFatigue": "studies.warehouse.duty",
    "rack_fatigue": "studies.warehouse.duty",
}

if TYPE_CHECKING:
    from .control.estimation import discrete_kalman, kalman_schedule
    from .control.noise import NoiseSpectrum
    from .control.sampled import (
        DiscreteCascade,
        DiscreteSystem,
        discrete_lqg,
        discretise,
        sampled_loop,
        scheduled_lqg,
    )
    from .control.streaming import StreamingShaper, shaper_table
    from .linear.frequency import FrequencyResponse, frequency_response, static_gain
    from .linear.reduction import (
        ErrorCurve,
        ReducedModel,
        balanced_truncation,
        error_vs_order,
        modal_truncation,
        smallest_order,
    )
    from .linear.statespace import CraneStateSpace, state_space
    from .response.simulation import SimulationResult, simulate
    from .studies.cases import Case, paper_case
    from .studies.optimise import load_optimise, optimise
    from .studies.sensitivity import load_sensitivity, sensitivity
    from .studies.warehouse.duty import RackFatigue, rack_fatigue


def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


#: the package version (the one source: pyproject.toml reads it from here)
__version__ = "0.1.0"

__all__ = [
    "BottomFrame",
    "Case",
    "Crane",
    "CraneStateSpace",
    "DampingSpec",
    "DiscreteCascade",
    "DiscreteSystem",
    "ErrorCurve",
    "FrequencyResponse",
    "HoistUnit",
    "LiftingCarriage",
    "Limits",
    "LoadPositionSweep",
    "MastSection",
    "Material",
    "Modes",
    "MultiBodyModel",
    "NoiseSpectrum",
    "NonFiniteResultError",
    "ParameterError",
    "ParameterTypeError",
    "RackFatigue",
    "RayleighDamping",
    "RayleighFit",
    "ReducedModel",
    "SimulationResult",
    "StreamingShaper",
    "TopGuideFrame",
    "balanced_truncation",
    "default_heights",
    "discrete_kalman",
    "discrete_lqg",
    "discretise",
    "error_vs_order",
    "fit_rayleigh",
    "frequency_response",
    "kalman_schedule",
    "load_optimise",
    "load_position_sweep",
    "load_sensitivity",
    "modal_truncation",
    "optimise",
    "paper_case",
    "paper_heights",
    "rack_fatigue",
    "sampled_loop",
    "scheduled_lqg",
    "sensitivity",
    "shaper_table",
    "simulate",
    "smallest_order",
    "state_space",
    "static_gain",
]
