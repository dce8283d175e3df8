"""Files: atomic writing (a reader sees the old complete file or the new one, never a torn
one) and plain JSON values.

Every file the project writes goes through :func:`atomic_write_bytes` (results ``.json``,
``.npz`` and ``.csv``, optimiser checkpoints, TOML, figures): the data goes to a temporary file
in the same folder, is flushed and ``fsync``-ed, then ``os.replace``-d over the target (atomic on
POSIX and Windows). A crash or kill at any moment leaves the old complete file (and at most a
stray ``.NAME.*.tmp``, removed when the writing process can still clean up) or the new one;
``tests/test_crash_safety.py`` kills writers mid-write to show it.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "to_jsonable",
]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``.

    A reader sees the old complete file or the new one, never a torn one; the new file gets
    the permissions of an ordinary new file (``0o666`` less the umask). Missing parent folders
    are created.

    Args:
        path: the target file.
        data: the whole new content.

    Raises:
        OSError: the folder or the file cannot be written (the temporary file is removed and
            the old file left as it was).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            _write_all(fh, data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates the file 0600; give it the permissions of an ordinary new file.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _write_all(fh, data: bytes) -> None:
    """Write ``data`` to the open temporary file (a seam for crash tests)."""
    fh.write(data)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8).

    Args:
        path: the target file.
        text: the whole new content.

    Raises:
        OSError: as :func:`atomic_write_bytes`.
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON values.

    Args:
        obj: mappings, sequences, NumPy arrays and scalars, Python numbers and strings, nested
            in any way.

    Returns:
        Mappings as dicts (keys as strings), sequences and NumPy arrays as lists, NumPy
        scalars as Python numbers, non-finite floats as ``None`` (JSON has no NaN or infinity),
        anything else as its ``str``.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, str) or obj is None:
        return obj
    return str(obj)
