"""Exceptions of heli_ft_control (the plant's Diverged lives in heli_sim.errors)."""


class ConfigError(ValueError):
    """A parameter file or value is invalid; the message names the parameter."""


class BagError(RuntimeError):
    """A bag cannot be used for what was asked; the message says what is missing."""
