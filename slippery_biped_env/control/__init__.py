"""HZD control: Bezier virtual constraints, the phase variable, the reference controllers, and
the friction estimate a controller can adapt to."""

from slippery_biped_env.control.bezier import (
    alpha_matrix,
    bezier,
    bezier_derivative,
    bezier_second_derivative,
)
from slippery_biped_env.control.controllers import (
    DEFAULT_PD_GAINS,
    REFERENCE_CONTROLLERS,
    InputOutputLinearizing,
    OutputPD,
    gait_parameter_vector,
)
from slippery_biped_env.control.friction_estimate import FrictionEstimator
from slippery_biped_env.control.gait_switch import GaitBlend
from slippery_biped_env.control.virtual_constraints import (
    PHASES,
    OutputTerms,
    VirtualConstraints,
    phase_position,
)

__all__ = [
    "DEFAULT_PD_GAINS",
    "PHASES",
    "REFERENCE_CONTROLLERS",
    "FrictionEstimator",
    "GaitBlend",
    "InputOutputLinearizing",
    "OutputPD",
    "OutputTerms",
    "VirtualConstraints",
    "alpha_matrix",
    "bezier",
    "bezier_derivative",
    "bezier_second_derivative",
    "gait_parameter_vector",
    "phase_position",
]
