"""Linear plants (placeholder)."""


def is_plant(obj) -> bool:
    return False


def place_roots_plant(*args, **kwargs):
    raise NotImplementedError
