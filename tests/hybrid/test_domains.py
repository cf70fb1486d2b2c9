"""Domains and foot modes: two types, one per idea, and the conversions between them."""

from __future__ import annotations

import pytest

from slippery_biped_env.hybrid import Domain, FootMode, edge_name


def test_each_single_support_domain_is_named_after_its_stance_foot_s_mode():
    for mode in FootMode:
        domain = Domain.of_stance(mode)
        assert domain.stance_mode is mode
        assert (domain.kind, domain.slip_direction, domain.vertex) == (
            mode.kind,
            mode.slip_direction,
            mode.vertex,
        )
    assert Domain.slip(-1) is Domain.SLIP_BACKWARD and FootMode.slip(1) is FootMode.SLIP_FORWARD
    with pytest.raises(ValueError, match="a mode per foot"):
        Domain.DOUBLE.stance_mode  # noqa: B018
    with pytest.raises(ValueError, match="slip direction"):
        FootMode.slip(0)


def test_a_double_support_edge_names_both_feet_s_modes():
    modes = (FootMode.STICK, FootMode.SLIP_FORWARD)
    assert edge_name(Domain.STICK, Domain.DOUBLE, impact=True, modes_after=modes) == "I:0->d0s"
