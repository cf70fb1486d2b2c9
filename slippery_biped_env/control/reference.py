"""The reference controller as a plain numeric function of the state.

:class:`ReferenceTorque` lives in :mod:`slippery_biped_env.hybrid.sampling`, beside the sampled
controller that the hybrid simulator builds from it; it is offered here too, where a user of the
controllers looks for it (the MuJoCo backend, warm starts and the probes use it).
"""

from slippery_biped_env.hybrid.sampling import STANCE_MODES, ReferenceTorque

__all__ = ["STANCE_MODES", "ReferenceTorque"]
