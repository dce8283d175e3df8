"""Results of a sweep with named axes, and their files (``.npz``, ``.csv``, a DataFrame)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import jax
import numpy as np

from jaxheli.io import to_jsonable
from jaxheli.pytree import key_name
from jaxheli.validity import count_reasons, reason_names, summary

if TYPE_CHECKING:
    import pandas as pd


# ------------------------------------------------------------------------------- result
@dataclasses.dataclass
class SweepResult:
    """Results of :func:`sweep` as NumPy arrays with named axes.

    See :meth:`reason_counts`, :meth:`invalid_points` and :meth:`validity_summary` for the
    validity of the points, :meth:`columns`, :meth:`to_csv`, :meth:`to_npz` and
    :meth:`to_dataframe` for flat tables and files.

    Attributes:
        axes: names of the leading axes of every array in ``values`` (a grid: the parameter
            names then ``"speed"``; random and LHS samples: ``("point",)``).
        coords: for a grid, each axis name to its 1-D values; for a sample, each parameter
            name to its ``(n,)`` values along ``"point"``.
        values: what ``fn`` returned, a pytree of arrays of shape ``shape + (per-point
            shape)``.
        valid: boolean array of ``shape``, False where a point has any reason code.
        mode: how the points were made (``"grid"``, ``"random"``, ``"lhs"``, ``"points"``).
        info: chunk size, devices, timings, the XLA compiler options, bytes per point, and
            ``reason_counts``.
        reasons: int32 array of ``shape``, the bit set of :mod:`jaxheli.validity` reasons of
            each point (0 = valid; ``trim_failed``, ``nonfinite``, ``high_advance_ratio``,
            ``reversed_flow``, ``flap_bandwidth``, ``parameter_out_of_range``,
            ``blade_stall``); -1 where a point is invalid without a recorded code (built by
            hand, or read from an older file). ``None`` at construction derives it from
            ``valid``.

    Raises:
        ValueError: at construction, ``reasons`` and ``valid`` differ in shape.
    """

    axes: tuple[str, ...]
    coords: dict[str, np.ndarray]
    values: Any
    valid: np.ndarray
    mode: str = "grid"
    info: dict = dataclasses.field(default_factory=dict)
    reasons: np.ndarray | None = None

    def __post_init__(self):
        self.valid = np.asarray(self.valid, bool)
        if self.reasons is None:  # results built by hand or read from an older file
            self.reasons = np.where(self.valid, 0, -1).astype(np.int32)
        self.reasons = np.asarray(self.reasons, np.int32)
        if self.reasons.shape != self.valid.shape:
            raise ValueError(
                f"SweepResult: reasons of shape {self.reasons.shape} != valid {self.valid.shape}"
            )

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of the points (the leading axes of every value array)."""
        return tuple(self.valid.shape)

    @property
    def n_points(self) -> int:
        """The number of points."""
        return int(self.valid.size)

    @property
    def n_invalid(self) -> int:
        """Points with any reason code (failed trim, non-finite output, outside the model)."""
        return int(self.valid.size - np.count_nonzero(self.valid))

    def reason_counts(self) -> dict[str, int]:
        """Invalid points per reason (a point may count under several).

        Returns:
            Every reason name of :data:`jaxheli.validity.REASONS` mapped to its number of points;
            plus ``"unknown"``, counting invalid points without a recorded code (results from
            files written before codes), when there are any.
        """
        counts = count_reasons(self.reasons)
        unknown = int(np.count_nonzero(self.reasons < 0))
        if unknown:
            counts["unknown"] = unknown
        return counts

    def invalid_points(self, reason: str | None = None) -> dict[str, np.ndarray]:
        """Where the invalid points are.

        Args:
            reason: a :data:`jaxheli.validity.REASONS` name: only the points flagged with it;
                ``None``: every invalid point.

        Returns:
            ``index`` (``(m, ndim)`` indices into :attr:`shape`), every parameter's value there
            (``(m,)`` each) and their ``reasons`` codes.

        Raises:
            ValueError: ``reason`` is not a reason name.
        """
        from jaxheli.validity import REASONS

        if reason is None:
            mask = ~self.valid
        else:
            if reason not in REASONS:
                raise ValueError(f"unknown reason {reason!r}: expected one of {list(REASONS)}")
            mask = (self.reasons > 0) & ((self.reasons & REASONS[reason]) != 0)
        out = {"index": np.argwhere(mask)}
        for k, v in self.point_coords().items():
            out[k] = np.asarray(v)[mask]
        out["reasons"] = self.reasons[mask]
        return out

    def validity_summary(self, max_examples: int = 3) -> str:
        """Text: how many points are invalid, per reason, with example coordinates.

        Args:
            max_examples: how many points of each reason are shown.

        Returns:
            The report of :func:`jaxheli.validity.summary`, with the leaves outside their range
            (``info["out_of_range"]``) where the sweep recorded them.
        """
        return summary(
            self.reasons, self.point_coords(), max_examples, self.info.get("out_of_range")
        )

    @property
    def param_names(self) -> tuple[str, ...]:
        """The names of ``coords`` (the swept parameters, ``speed`` included)."""
        return tuple(self.coords)

    def __getitem__(self, key):
        """``result["roots"]``: an entry of a dict / NamedTuple output."""
        if isinstance(self.values, Mapping):
            return self.values[key]
        if hasattr(self.values, "_fields") and isinstance(key, str):
            return getattr(self.values, key)
        return self.values[key]

    def point_coords(self) -> dict[str, np.ndarray]:
        """Each parameter's value at every point.

        Returns:
            Each parameter name mapped to an array of :attr:`shape` (a grid's axes broadcast
            against each other).
        """
        if self.mode != "grid":
            return dict(self.coords)
        grids = np.meshgrid(*(self.coords[a] for a in self.axes), indexing="ij")
        return dict(zip(self.axes, grids, strict=True))

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns, one row per point.

        Returns:
            The parameters, then every output component (``roots[0]``...; complex values stay
            complex), then ``valid`` and ``reasons``: each an ``(n_points,)`` array, in C order of
            :attr:`shape`.
        """
        cols = {k: np.ravel(v) for k, v in self.point_coords().items()}
        n = self.n_points
        for name, leaf in _named_leaves(self.values):
            flat = np.asarray(leaf).reshape(n, -1)
            if flat.shape[1] == 1 and np.ndim(leaf) == len(self.shape):
                cols[name] = flat[:, 0]
            else:
                per = np.asarray(leaf).shape[len(self.shape) :]
                for j, idx in enumerate(np.ndindex(*per)):
                    cols[f"{name}[{','.join(map(str, idx))}]"] = flat[:, j]
        cols["valid"] = np.ravel(self.valid)
        cols["reasons"] = np.ravel(self.reasons)
        return cols

    def to_dataframe(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per point (pandas is imported here; not a dependency).

        Returns:
            A ``pandas.DataFrame`` of :meth:`columns`.

        Raises:
            ImportError: pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "SweepResult.to_dataframe needs pandas (pip install pandas); "
                "or use .columns(), .to_npz() or .to_csv()"
            ) from None
        return pd.DataFrame(self.columns())

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write :meth:`columns` as CSV, one row per point, atomically.

        RFC 4180 CSV through the :mod:`csv` module: names such as ``A[0,1]`` are quoted, so a
        reader that goes by column name (``csv.DictReader``, ``pandas.read_csv``) finds every
        column. Complex columns are split into ``NAME_re`` / ``NAME_im``; floats are written with
        17 significant digits (exact round trip); ``valid`` is 1 or 0, ``reasons`` the reason
        code and ``reason_names`` its names joined by ``;`` (empty when valid, see
        :mod:`jaxheli.validity`).

        Args:
            path: the file to write (replaced atomically, :func:`jaxheli.io.atomic_write_text`).

        Raises:
            OSError: the file cannot be written.
        """
        from jaxheli.io import atomic_write_text

        names, data = [], []
        for k, v in self.columns().items():
            if np.iscomplexobj(v):
                names += [f"{k}_re", f"{k}_im"]
                data += [v.real, v.imag]
            else:
                names.append(k)
                data.append(v.astype(int) if v.dtype == bool else v)
        names.append("reason_names")
        data.append(np.array([";".join(reason_names(c)) for c in np.ravel(self.reasons)]))
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(names)
        for row in zip(*data, strict=True):
            writer.writerow([_csv_cell(x) for x in row])
        atomic_write_text(path, buf.getvalue())

    def to_npz(self, path: str | os.PathLike) -> None:
        """Write an ``.npz`` (``coord:NAME``, ``value:PATH``, ``valid``, ``reasons``, ``meta`` as
        JSON), atomically; :meth:`from_npz` reads it back.

        Args:
            path: the file to write (replaced atomically, :func:`jaxheli.io.atomic_write_bytes`).

        Raises:
            OSError: the file cannot be written.
        """
        from jaxheli.io import atomic_write_bytes

        arrays = {f"coord:{k}": np.asarray(v) for k, v in self.coords.items()}
        leaves = _named_leaves(self.values)
        for name, leaf in leaves:
            arrays[f"value:{name}"] = np.asarray(leaf)
        arrays["valid"] = self.valid
        arrays["reasons"] = self.reasons
        meta = {
            "axes": list(self.axes),
            "mode": self.mode,
            "coords": list(self.coords),
            "values": [n for n, _ in leaves],
            "structure": _structure_kind(self.values),
            "info": to_jsonable(self.info),
        }
        arrays["meta"] = np.array(json.dumps(meta))
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> SweepResult:
        """Read a file written by :meth:`to_npz`.

        Args:
            path: the ``.npz`` file.

        Returns:
            The result, its values as a dict of arrays by dotted name (or one array where the
            sweep returned one); a file without ``reasons`` gets -1 at its invalid points.

        Raises:
            OSError: the file cannot be read.
            ValueError: the file is not one NumPy reads without pickles.
            KeyError: the file lacks an entry :meth:`to_npz` writes.
        """
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            coords = {k: z[f"coord:{k}"] for k in meta["coords"]}
            vals = {k: z[f"value:{k}"] for k in meta["values"]}
            valid = z["valid"]
            reasons = z["reasons"] if "reasons" in z.files else None
        values: Any = vals
        if meta["structure"] == "array":
            values = vals["value"]
        return cls(tuple(meta["axes"]), coords, values, valid, meta["mode"], meta["info"], reasons)


def _csv_cell(x) -> str:
    if isinstance(x, (np.floating, float)):
        return repr(float(x))  # shortest exact round trip; nan, inf as Python writes them
    return str(x)


def _named_leaves(values) -> list[tuple[str, Any]]:
    """``(name, leaf)`` of a pytree: ``"roots"``, ``"trim.converged"``; one array: ``"value"``."""
    flat, _ = jax.tree_util.tree_flatten_with_path(values)
    out = []
    for path, leaf in flat:
        name = ".".join(key_name(k) for k in path) or "value"
        out.append((name, leaf))
    return out


def _structure_kind(values) -> str:
    return "array" if not jax.tree_util.tree_flatten_with_path(values)[0][0][0] else "tree"
