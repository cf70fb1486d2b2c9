"""The exact stick/slip hybrid simulator of a planar biped on Coulomb-friction ground."""

from slippery_biped_env.hybrid.contact import (
    AffineDomainDynamics,
    Impact,
    domain_dynamics,
    slipping_impact,
    sticking_impact,
)
from slippery_biped_env.hybrid.controller import (
    ControlContext,
    Controller,
    JointPD,
    PassiveController,
)
from slippery_biped_env.hybrid.domains import PAPER_EDGES, Domain, FootMode, FootModes, edge_name
from slippery_biped_env.hybrid.events import FAULT_REASONS, AdvanceResult, Event, Fault
from slippery_biped_env.hybrid.guards import GUARDS, Guard, GuardSlot
from slippery_biped_env.hybrid.sampling import ReferenceTorque, SampleClock
from slippery_biped_env.hybrid.simulator import (
    HybridSimulator,
    Observation,
    SimulationFault,
    SimulatorState,
    Trajectory,
)
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = [
    "FAULT_REASONS",
    "GUARDS",
    "PAPER_EDGES",
    "AdvanceResult",
    "AffineDomainDynamics",
    "ControlContext",
    "Controller",
    "Domain",
    "Event",
    "Fault",
    "FootMode",
    "FootModes",
    "FrictionField",
    "Guard",
    "GuardSlot",
    "HybridSimulator",
    "Impact",
    "JointPD",
    "Observation",
    "PassiveController",
    "ReferenceTorque",
    "SampleClock",
    "SimulationFault",
    "SimulatorState",
    "Trajectory",
    "domain_dynamics",
    "edge_name",
    "slipping_impact",
    "sticking_impact",
]
