"""Built-in helicopters, shipped as TOML files beside this module."""

from __future__ import annotations

from importlib import resources

from jaxheli.model._helicopter import Helicopter

__all__ = [
    "load",
    "names",
    "path",
]


def names() -> list[str]:
    """Names of the built-in helicopters."""
    return sorted(
        p.name[: -len(".toml")]
        for p in resources.files(__name__).iterdir()
        if p.name.endswith(".toml")
    )


def path(name: str):
    """Path of the TOML file of preset ``name``."""
    if name not in names():
        raise ValueError(f"unknown preset {name!r}: available are {names()}")
    return resources.files(__name__) / f"{name}.toml"


def load(name: str) -> Helicopter:
    """Load preset ``name`` (see :func:`names`)."""
    with resources.as_file(path(name)) as p:
        return Helicopter.from_toml(p)
