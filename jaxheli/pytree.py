"""Frozen dataclasses that are JAX pytrees, with range checks on user construction only.

A part is declared with :func:`part`. Its float fields are pytree leaves; fields marked
``static`` (names, blade counts, rotation direction) are static metadata, so changing them
recompiles. Each leaf field carries its unit and allowed range in ``dataclasses.field``
metadata; ``__post_init__`` checks concrete values against that range and names the field,
the value and the range on failure.

JAX rebuilds pytrees when it traces, vmaps or maps over them (``tree_map`` with tracers,
zeros for tangents, batched arrays...). Those rebuilds go through ``_unflatten`` below, which
bypasses ``__init__``: validation belongs to user input, not to JAX's internal plumbing.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

__all__ = [
    "bounds_text",
    "check_value",
    "field_lines",
    "fields_doc",
    "is_concrete",
    "key_name",
    "leaf",
    "leaf_fields",
    "part",
    "range_text",
    "replace",
    "static",
]


def leaf(
    unit: str,
    doc: str,
    *,
    default: Any = dataclasses.MISSING,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """A float leaf of a part: its SI unit, a one-line meaning, and its allowed range.

    Args:
        unit: the SI unit (``"-"`` for dimensionless), shown in messages and docs.
        doc: one line saying what the value means.
        default: the default value; omitted, the field is required.
        gt: exclusive lower bound, in ``unit``; ``None``: none.
        ge: inclusive lower bound.
        lt: exclusive upper bound.
        le: inclusive upper bound.

    Returns:
        A ``dataclasses.field`` carrying this metadata, for a class decorated with :func:`part`.
    """
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "static": False}
    return dataclasses.field(default=default, metadata=meta)


def static(doc: str, *, default: Any = dataclasses.MISSING, choices: tuple | None = None) -> Any:
    """Static metadata of a part (not differentiable; a change recompiles).

    Args:
        doc: one line saying what the value means.
        default: the default value; omitted, the field is required.
        choices: the allowed values (type and value must match one); ``None``: any.

    Returns:
        A ``dataclasses.field`` carrying this metadata, for a class decorated with :func:`part`.
    """
    meta = {"doc": doc, "static": True, "choices": choices}
    return dataclasses.field(default=default, metadata=meta)


def range_text(meta: dict) -> str:
    """The allowed range of a leaf with its unit: ``"> 0 and < 50 m"``, or ``"finite"``.

    Args:
        meta: a leaf's field metadata (from :func:`leaf`).

    Returns:
        The range as text, as error messages print it.
    """
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if meta.get(key) is not None:
            parts.append(f"{sym} {meta[key]:g}")
    unit = meta.get("unit", "")
    text = " and ".join(parts) if parts else "finite"
    return f"{text} {unit}".strip() if parts else "finite"


def bounds_text(meta: dict) -> str:
    """The allowed range of a leaf without its unit: ``"> 0 and < 50"``, or ``"any finite"``.

    Args:
        meta: a leaf's field metadata (from :func:`leaf`).

    Returns:
        The range as text.
    """
    parts = [
        f"{sym} {meta[key]:g}"
        for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
        if meta.get(key) is not None
    ]
    return " and ".join(parts) if parts else "any finite"


def _default_text(f: dataclasses.Field) -> str | None:
    """The default of a field as text, None where it has none (the field is required)."""
    if f.default is not dataclasses.MISSING:
        d = f.default
        return f"{d:g}" if isinstance(d, float) else repr(d)
    if f.default_factory is not dataclasses.MISSING:  # pragma: no cover - parts use none
        return "(built)"
    return None


def field_lines(cls: type) -> list[dict]:
    """What a user needs to know of each field of the part class ``cls``, from its metadata.

    Args:
        cls: a class decorated with :func:`part`.

    Returns:
        One dict a field, in declaration order, with ``name``, ``kind`` (``"leaf"``,
        ``"static"`` or ``"part"``), ``unit``, ``range`` (text), ``default`` (text, None where
        required) and ``doc``.
    """
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata
        default = _default_text(f)
        if meta.get("static", False):
            choices = meta.get("choices")
            rng = "one of " + ", ".join(repr(c) for c in choices) if choices else "any"
            out.append({"name": f.name, "kind": "static", "unit": "", "range": rng,
                        "default": default, "doc": meta.get("doc", "")})  # fmt: skip
        elif "unit" in meta:
            out.append({"name": f.name, "kind": "leaf", "unit": meta["unit"],
                        "range": bounds_text(meta), "default": default,
                        "doc": meta.get("doc", "")})  # fmt: skip
        else:
            typ = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
            doc = f"the {typ} part ([{f.name}] in TOML)"
            out.append({"name": f.name, "kind": "part", "unit": "", "range": "",
                        "default": default, "doc": doc})  # fmt: skip
    return out


def fields_doc(cls: type) -> str:
    """The ``Fields`` section that :func:`part` appends to a part's docstring.

    Args:
        cls: a class decorated with :func:`part`.

    Returns:
        Each field with its unit, allowed range and default (or "required"), then its meaning,
        two lines a field below a heading.
    """
    lines = ["Fields (unit; allowed range; default):", ""]
    for item in field_lines(cls):
        default = "required" if item["default"] is None else f"default {item['default']}"
        if item["kind"] == "leaf":
            unit = "dimensionless (-)" if item["unit"] == "-" else item["unit"]
            head = f"{unit}; {item['range']}; {default}"
        elif item["kind"] == "static":
            head = f"static (a change recompiles); {item['range']}; {default}"
        else:
            head = f"part; {default}"
        lines.append(f"    {item['name']} : {head}")
        lines.append(f"        {item['doc']}")
    return "\n".join(lines)


def is_concrete(value: Any) -> bool:
    """Whether ``value`` is a concrete number or array (not a tracer).

    Args:
        value: anything.

    Returns:
        True for Python numbers and NumPy / committed JAX arrays, False for tracers and
        anything else.
    """
    if isinstance(value, jax.core.Tracer):
        return False
    return isinstance(value, (int, float, np.ndarray, np.generic, jax.Array))


def check_value(path: str, value: Any, meta: dict) -> None:
    """Check a concrete ``value`` of the leaf at ``path`` against ``meta``'s range.

    A traced value (inside jit/vmap/grad) is not checked here: :mod:`jaxheli.validity` does it.

    Args:
        path: the dotted path named in the message (``rotor.radius``).
        value: the value, a number or array in the leaf's unit.
        meta: the leaf's field metadata (from :func:`leaf`).

    Raises:
        TypeError: ``value`` is not a real number or array (a bool, a container, a complex
            number).
        ValueError: ``value`` is not finite or outside the range; the message names ``path``,
            the (first offending) value and the range.
    """
    if isinstance(value, bool) or not is_concrete(value):
        if isinstance(value, jax.core.Tracer):
            return  # traced (inside jit/vmap/grad): checked by jaxheli.validity instead
        # A container would also silently change the pytree structure: ask for an array.
        raise TypeError(
            f"{path} = {value!r}: expected a number (or array) in {meta.get('unit', '')}"
        )
    unit = meta.get("unit", "")
    if np.iscomplexobj(value):
        raise TypeError(f"{path} = {value!r}: expected a real number (or array) in {unit}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{path} = {value!r}: expected a number (or array) in {unit}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{path} = {value!r} {unit}: must be finite (got NaN or inf)")
    bad = np.zeros(arr.shape, bool)
    if meta.get("gt") is not None:
        bad |= ~(arr > meta["gt"])
    if meta.get("ge") is not None:
        bad |= ~(arr >= meta["ge"])
    if meta.get("lt") is not None:
        bad |= ~(arr < meta["lt"])
    if meta.get("le") is not None:
        bad |= ~(arr <= meta["le"])
    if np.any(bad):
        shown = arr[bad].ravel()[0] if arr.ndim else float(arr)
        raise ValueError(f"{path} = {shown:g} {unit}: out of range, must be {range_text(meta)}")


def part(section: str) -> Callable[[type], type]:
    """Class decorator: frozen dataclass + pytree registration + range checks.

    The decorated class's constructor raises ``ValueError`` (out of range, a static value not
    among its ``choices``) or ``TypeError`` (not a real number) naming the field; rebuilds by
    JAX skip the checks. Its docstring gets the ``Fields`` section of :func:`fields_doc`.

    Args:
        section: the TOML table name (``rotor``, ``tailplane``...), used in error messages as
            the first half of the dotted path (``rotor.radius``).

    Returns:
        The decorator: it takes the class and returns it as a frozen, keyword-only dataclass
        registered as a pytree (leaf fields as children, static fields as metadata).
    """

    def wrap(cls):
        user_check = getattr(cls, "_check", None)

        def __post_init__(self):
            for f in dataclasses.fields(self):
                value = getattr(self, f.name)
                path = f"{section}.{f.name}" if section else f.name
                if f.metadata.get("static", False):
                    choices = f.metadata.get("choices")
                    if choices is not None and not any(
                        type(value) is type(c) and value == c for c in choices
                    ):
                        raise ValueError(f"{path} = {value!r}: must be one of {choices}")
                    continue
                if dataclasses.is_dataclass(value):
                    continue
                if "unit" in f.metadata:
                    if isinstance(value, int) and not isinstance(value, bool):
                        object.__setattr__(self, f.name, float(value))
                        value = float(value)
                    check_value(path, value, f.metadata)
            if user_check is not None:
                user_check(self)

        # Must exist before ``dataclasses.dataclass`` runs: the generated ``__init__`` only
        # calls ``__post_init__`` when the class has one at decoration time.
        cls.__post_init__ = __post_init__
        cls = dataclasses.dataclass(frozen=True, eq=False, kw_only=True)(cls)
        fields = dataclasses.fields(cls)
        data = [f.name for f in fields if not f.metadata.get("static", False)]
        meta = [f.name for f in fields if f.metadata.get("static", False)]
        cls._section = section
        cls._data_fields = tuple(data)
        cls._meta_fields = tuple(meta)

        def flatten_with_keys(obj):
            children = [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in data]
            return children, tuple(getattr(obj, n) for n in meta)

        def flatten(obj):
            return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

        def unflatten(aux, children):
            obj = object.__new__(cls)
            for n, v in zip(data, children, strict=True):
                object.__setattr__(obj, n, v)
            for n, v in zip(meta, aux, strict=True):
                object.__setattr__(obj, n, v)
            return obj

        jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)

        def __repr__(self):
            items = []
            for f in dataclasses.fields(self):
                v = getattr(self, f.name)
                if is_concrete(v) and np.ndim(v) == 0 and not isinstance(v, int):
                    items.append(f"{f.name}={float(v):.6g}")
                else:
                    items.append(f"{f.name}={v!r}")
            return f"{cls.__name__}({', '.join(items)})"

        cls.__repr__ = __repr__
        # Rendered from the field metadata, so help() cannot drift from the checks.
        head = inspect.cleandoc(cls.__doc__ or cls.__name__)
        cls.__doc__ = f"{head}\n\n{fields_doc(cls)}\n"
        return cls

    return wrap


def leaf_fields(obj: Any, prefix: str = "") -> list[tuple[str, Any, dict]]:
    """Every float leaf of a part, recursing into the parts it holds, in pytree order.

    Leaves of a part declared ``absent`` are left out: they describe nothing.

    Args:
        obj: a part (a :class:`~jaxheli.Helicopter`, its ``rotor``..., a
            :class:`~jaxheli.Flight`).
        prefix: prepended to every path (``"flight."``).

    Returns:
        ``(dotted path, value, metadata)`` of each leaf.
    """
    out = []
    if getattr(obj, "absent", False):
        return out
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        path = f"{prefix}{f.name}"
        if f.metadata.get("static", False):
            continue
        if dataclasses.is_dataclass(value):
            out += leaf_fields(value, f"{path}.")
        elif "unit" in f.metadata:
            out.append((path, value, dict(f.metadata)))
    return out


def key_name(k: Any) -> str:
    """The name of one step of a pytree path (an attribute, a dict key or an index).

    Args:
        k: a key of ``jax.tree_util`` (``GetAttrKey``, ``DictKey``, ``SequenceKey``...).

    Returns:
        Its name, key or index as text; ``str(k)`` for any other key.
    """
    for attr in ("name", "key", "idx"):
        if hasattr(k, attr):
            return str(getattr(k, attr))
    return str(k)


def replace(obj: Any, **changes: Any) -> Any:
    """Functional update that skips validation (for traced values inside jit/grad/vmap).

    Args:
        obj: a part (a frozen dataclass).
        **changes: new values of some of its fields, by name.

    Returns:
        A new object of ``obj``'s type with ``changes`` applied, the other fields shared.

    Raises:
        KeyError: a name in ``changes`` is not a field of ``obj``.
    """
    new = object.__new__(type(obj))
    for f in dataclasses.fields(obj):
        object.__setattr__(new, f.name, changes.pop(f.name, getattr(obj, f.name)))
    if changes:
        raise KeyError(f"{type(obj).__name__} has no field(s) {sorted(changes)}")
    return new
