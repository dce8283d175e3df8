"""Built-in helicopters, shipped as TOML files beside this module."""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable

from jaxheli.model._helicopter import Helicopter

__all__ = [
    "load",
    "names",
    "path",
]


def names() -> list[str]:
    """Names of the built-in helicopters.

    Returns:
        The preset names, sorted (``"bo105"``, ...), each accepted by :func:`load`.
    """
    return sorted(
        p.name[: -len(".toml")]
        for p in resources.files(__name__).iterdir()
        if p.name.endswith(".toml")
    )


def path(name: str) -> Traversable:
    """Path of the TOML file of preset ``name``.

    Args:
        name: a preset name (see :func:`names`).

    Returns:
        The file inside the package, an ``importlib.resources`` ``Traversable`` (a
        ``pathlib.Path`` unless the package is imported from a zip;
        ``importlib.resources.as_file`` gives a real file in every case).

    Raises:
        ValueError: ``name`` is not a preset; the message lists the available ones.
    """
    if name not in names():
        raise ValueError(f"unknown preset {name!r}: available are {names()}")
    return resources.files(__name__) / f"{name}.toml"


def load(name: str) -> Helicopter:
    """Load preset ``name`` (see :func:`names`).

    Args:
        name: a preset name.

    Returns:
        The helicopter described by the preset's TOML file.

    Raises:
        ValueError: ``name`` is not a preset.
    """
    with resources.as_file(path(name)) as p:
        return Helicopter.from_toml(p)
