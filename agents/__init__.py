"""Agents for SlipperyBiped-v0: the reference HZD policy and residual-RL agents on top of it."""

__all__: list[str] = []
