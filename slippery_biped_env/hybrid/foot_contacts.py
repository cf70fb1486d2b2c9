"""What each foot's contact is doing: its mode, the friction under it and the patch edge ahead.

One record serves single and double support alike. Foot 0 is the stance foot and foot 1 the
other; in single support only foot 0's friction and boundary are read, and in flight none. A
foot that slides carries the friction of the ground just ahead of it in its slip direction and
the next friction-patch boundary it would cross: the ``patch`` guard watches that boundary, and
crossing it is the same rule for either foot (:meth:`FootContacts.cross_patch`).
"""

from __future__ import annotations

import numpy as np

from slippery_biped_env.hybrid.domains import AIRBORNE, Domain, FootMode, FootModes
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["FAR", "FootContacts"]

FAR = 1e12  # m: stands in for "no friction-patch boundary ahead"
#: What each foot does in each domain but double support (read at every control period).
_SINGLE_SUPPORT_MODES: dict[Domain, FootModes] = {
    domain: AIRBORNE if domain is Domain.FLIGHT else (domain.stance_mode, FootMode.FLIGHT)
    for domain in Domain
    if domain is not Domain.DOUBLE
}


class FootContacts:
    """Per foot (stance foot, other foot): mode in double support, mu, and boundary ahead (m)."""

    __slots__ = ("boundaries", "modes", "mu")

    def __init__(self, default_mu: float):
        #: Each foot's mode in double support; in single support only foot 0's is meaningful.
        self.modes: FootModes = (FootMode.STICK, FootMode.FLIGHT)
        #: The friction coefficient under each foot (ahead of it, if it slides).
        self.mu = np.full(2, default_mu)
        #: Each sliding foot's next friction-patch boundary in its slip direction (m), else FAR.
        self.boundaries = np.full(2, FAR)

    def restart(self, default_mu: float) -> None:
        """Both feet on ground of ``default_mu``, no boundary ahead, the stance foot sticking."""
        self.modes = (FootMode.STICK, FootMode.FLIGHT)
        self.mu[:] = default_mu
        self.boundaries[:] = FAR

    def of(self, domain: Domain) -> FootModes:
        """What each foot does in ``domain``: ``STICK``, a slipping mode, or ``FLIGHT`` (off the
        ground)."""
        if domain is Domain.DOUBLE:
            return self.modes
        return _SINGLE_SUPPORT_MODES[domain]

    def swap(self) -> None:
        """The other foot becomes the stance foot (the legs are relabelled)."""
        self.mu[:] = self.mu[::-1].copy()

    def slide_from(self, foot: int, x: float, sigma: int, friction: FrictionField) -> None:
        """Foot ``foot`` at ``x`` (m) slides in direction ``sigma``: the friction just ahead of
        it, and the next boundary beyond (:meth:`set_boundary`)."""
        self.mu[foot] = friction.mu_at(friction.just_ahead(x, sigma))
        self.set_boundary(foot, x, sigma, friction)

    def set_boundary(self, foot: int, x: float, sigma: int, friction: FrictionField) -> None:
        """The next boundary ahead of foot ``foot`` at ``x`` (m) sliding in ``sigma``, from just
        ahead of it (:meth:`.FrictionField.just_ahead`); FAR for a foot that does not slide."""
        ahead = friction.just_ahead(x, sigma)
        self.boundaries[foot] = self.boundary_beyond(friction, ahead, sigma)

    def cross_patch(self, foot: int, sigma: int, friction: FrictionField) -> None:
        """Foot ``foot``, sliding in ``sigma``, reaches its boundary: the ground beyond it."""
        crossed = float(self.boundaries[foot])
        self.mu[foot] = friction.mu_beyond(crossed, sigma)
        self.boundaries[foot] = self.boundary_beyond(friction, crossed, sigma)

    @staticmethod
    def boundary_beyond(friction: FrictionField, x: float, sigma: int) -> float:
        """The first boundary strictly past ``x`` in direction ``sigma``, within +-FAR (FAR for a
        foot that does not slide)."""
        if not sigma:
            return FAR
        return min(max(float(friction.next_boundary(x, sigma)), -FAR), FAR)  # (np.clip: 5 us)
