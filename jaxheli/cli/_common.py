"""What every ``jaxheli`` command shares: errors, exit statuses, input parsing, the options
defined once (``--speed``, ``--density``, ``--climb-angle``, ``--model``), output checks.

A command added by another package (``optim`` adds ``optimise`` and ``demo``) uses these
through :mod:`jaxheli.cli`."""

from __future__ import annotations

import _thread
import argparse
import contextlib
import math
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from jaxheli.model import Flight, Helicopter

PROG = "jaxheli"

#: Largest number of speeds one ``--speed`` may expand to.
MAX_SPEEDS = 10_000

#: Exit statuses of every command.
EXIT_OK = 0
EXIT_INVALID = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_STATUS_HELP = """exit status:
  0    success: every point trimmed and inside the model (optimise: the design is feasible)
  1    ran, but some point did not trim, is outside the model's validity (a reason code of
       jaxheli.validity, shown per point), or the optimised design is infeasible
  2    bad input (one line on stderr starting 'jaxheli: error:'); nothing was computed
  130  interrupted (Ctrl-C); optimise says where its last checkpoint is
A traceback is a bug in jaxheli: please report it."""


class InputError(Exception):
    """Bad user input: reported as one ``jaxheli: error:`` line, exit status 2."""


class Interrupted(Exception):
    """Ctrl-C during a command that has something to say about it (where its last
    checkpoint is): exit status 130 with that note."""


class _InterruptGuard:
    """Ctrl-C that is never lost.

    Python's default handler raises ``KeyboardInterrupt`` in whatever Python code the main
    thread runs at that moment. When that is a garbage-collection callback (JAX registers one
    that runs during compilation), Python prints "Exception ignored" with a traceback and
    carries on: a command interrupted while it compiles would run to its end. So the handler
    here records the interrupt, raises, and has a watchdog thread raise it again every second
    until the command says it has handled it (:meth:`handled`); while the handler is
    installed, an interrupt that Python ignores that way is not printed (it is not lost)."""

    def __init__(self):
        self._arrived = False
        self._done = threading.Event()
        self._lock = threading.Lock()  # no re-raise after the command has handled it

    def _handler(self, signum, frame):
        if not self._arrived:
            self._arrived = True
            threading.Thread(target=self._watch, args=(self._done,), daemon=True).start()
        raise KeyboardInterrupt

    def _watch(self, done: threading.Event) -> None:
        while not done.wait(1.0):
            with self._lock:
                if not done.is_set():
                    _thread.interrupt_main(signal.SIGINT)

    def handled(self) -> bool:
        """Whether Ctrl-C arrived during the command; stops the watchdog."""
        with self._lock:
            self._done.set()
        return self._arrived

    @contextlib.contextmanager
    def installed(self):
        """The handler for the duration of one command (in the main thread; elsewhere,
        Python's own)."""
        self._arrived, self._done = False, threading.Event()
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = signal.signal(signal.SIGINT, self._handler)
        hook = sys.unraisablehook

        def quiet_interrupts(unraisable):
            if not (self._arrived and unraisable.exc_type is KeyboardInterrupt):
                hook(unraisable)

        sys.unraisablehook = quiet_interrupts
        try:
            yield self
        finally:
            self._done.set()
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = hook


#: The command line's Ctrl-C handling (see :class:`_InterruptGuard`).
interrupt_guard = _InterruptGuard()


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, with the exit-status table kept as written."""

    def _fill_text(self, text, width, indent):
        if text.startswith("exit status:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise :class:`InputError` instead of exiting."""

    def error(self, message: str) -> NoReturn:  # noqa: D401 - argparse API
        """Raise the parse error instead of printing usage and exiting.

        Args:
            message: argparse's message.

        Returns:
            Never: it always raises.

        Raises:
            InputError: always, with ``message``.
        """
        raise InputError(message)


def one_line(message: object) -> str:
    """``message`` on one line (whitespace runs collapsed).

    Args:
        message: anything with a ``str``.

    Returns:
        The one-line text.
    """
    return " ".join(str(message).split())


# --------------------------------------------------------------------------- numbers
def parse_number(text: str, what: str) -> float:
    """A finite float from ``text``.

    Args:
        text: the number as typed.
        what: the start of the error message (``"bad --density"``).

    Returns:
        The number.

    Raises:
        InputError: not a number, or not finite.
    """
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{what}: {text.strip()!r} is not a finite number")
    return value


def parse_positive(text: str, what: str) -> float:
    """A finite float > 0.

    Args:
        text: the number as typed.
        what: the start of the error message.

    Returns:
        The number.

    Raises:
        InputError: not a finite number, or not positive.
    """
    return _parse_bounded(text, what, lambda v: v > 0, "must be positive")


def parse_nonnegative(text: str, what: str) -> float:
    """A finite float >= 0.

    Args:
        text: the number as typed.
        what: the start of the error message.

    Returns:
        The number.

    Raises:
        InputError: not a finite number, or negative.
    """
    return _parse_bounded(text, what, lambda v: v >= 0, "must be >= 0")


def _parse_bounded(text: str, what: str, ok: Callable[[float], bool], rule: str) -> float:
    v = parse_number(text, what)
    if not ok(v):
        raise InputError(f"{what}: {text.strip()!r} {rule}")
    return v


def parse_count(text: str, what: str, *, minimum: int = 1, limit: int | None = None) -> int:
    """An integer in ``[minimum, limit]``.

    Args:
        text: the integer as typed.
        what: the start of the error message.
        minimum: the least value allowed.
        limit: the largest value allowed (``None``: no limit).

    Returns:
        The integer.

    Raises:
        InputError: not an integer, or out of range (the limit named).
    """
    try:
        v = int(text)
    except ValueError:
        raise InputError(f"{what}: {text!r} is not an integer") from None
    if v < minimum:
        raise InputError(f"{what}: must be at least {minimum}, got {v}")
    if limit is not None and v > limit:
        raise InputError(f"{what}: {v:,} is more than the {limit:,} allowed")
    return v


def parse_values(
    text: str, what: str, *, limit: int = 1_000_000, unit: str = "", noun: str = "values"
) -> list[float]:
    """Numbers from ``START:STOP:STEP`` (STOP included when it lies on the grid), a comma list
    ``a,b,c`` or a single number; at most ``limit`` of them.

    Args:
        text: the specification as typed.
        what: the start of every error message.
        limit: the most values allowed.
        unit: words the messages' unit (e.g. ``" (knots)"``).
        noun: what the values are called in the messages.

    Returns:
        The values, in order.

    Raises:
        InputError: an empty or malformed specification, a zero or wrong-way step, a
            non-finite number, or more than ``limit`` values.
    """
    spec = text.strip()
    if not spec:
        raise InputError(f"{what}: empty")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError(f"{what}: expected START:STOP:STEP{unit}, a comma list or a number")
        start, stop, step = (parse_number(p, what) for p in parts)
        if step == 0.0:
            raise InputError(f"{what}: STEP must not be zero")
        if (stop - start) * step < 0:
            raise InputError(f"{what}: STEP {step:g} does not lead from {start:g} to {stop:g}")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > limit:
            raise InputError(f"{what}: {count} {noun}, at most {limit} allowed")
        # round away the float noise of start + i step (0.1 + 0.2...)
        return [round(start + i * step, 12) + 0.0 for i in range(count)]
    items = spec.split(",")
    if len(items) > limit:
        raise InputError(f"{what}: {len(items)} {noun}, at most {limit} allowed")
    out = []
    for item in items:
        if not item.strip():
            raise InputError(f"{what}: empty item in the comma list")
        out.append(parse_number(item, what))
    return out


def parse_speeds(text: str) -> list[float]:
    """Speeds in knots from ``START:STOP:STEP`` (STOP included when it lies on the grid), a
    comma list ``0,40,80`` or a single number.

    Args:
        text: ``--speed`` as typed.

    Returns:
        The speeds (kt).

    Raises:
        InputError: as :func:`parse_values`, at most ``MAX_SPEEDS`` speeds.
    """
    return parse_values(
        text, f"bad --speed {text!r}", limit=MAX_SPEEDS, unit=" (knots)", noun="speeds"
    )


# --------------------------------------------------------------------------- options
def add_helicopter_argument(parser: argparse.ArgumentParser) -> None:
    """Add the positional ``PRESET_OR_TOML``.

    Args:
        parser: the subcommand's parser.
    """
    parser.add_argument("helicopter", metavar="PRESET_OR_TOML", help="preset name or TOML file")


def add_speed_option(parser: argparse.ArgumentParser, default: str, what: str = "") -> None:
    """Add ``--speed`` (knots).

    Args:
        parser: the subcommand's parser.
        default: the default specification (``"0:120:20"``).
        what: the start of the help text (default: "speeds in knots").
    """
    parser.add_argument(
        "--speed",
        default=default,
        help=(what or "speeds in knots")
        + ": START:STOP:STEP (STOP included when on the grid), a comma list 0,40,80 or one "
        "number; write --speed=-20:0:10 for negative starts (default %(default)s)",
    )


def add_flight_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--density`` (kg/m^3) and ``--climb-angle`` (deg).

    Args:
        parser: the subcommand's parser.
    """
    parser.add_argument(
        "--density",
        type=lambda s: parse_number(s, "bad --density"),
        default=1.225,
        help="air density in kg/m^3 (default %(default)s)",
    )
    parser.add_argument(
        "--climb-angle",
        type=lambda s: parse_number(s, "bad --climb-angle"),
        default=0.0,
        help="flight-path angle in degrees, climb positive (default %(default)s)",
    )


#: What each linear model is, for ``--model``'s help.
MODEL_HELP = {
    "longitudinal": "longitudinal (u, w, q, theta; about the symmetric trim)",
    "lateral": "lateral (v, p, r, phi[, psi]; about the full trim)",
    "coupled": "coupled (8-state body axes; about the full trim)",
}


def add_model_option(
    parser: argparse.ArgumentParser, choices: Sequence[str], default: str | None = "longitudinal"
) -> None:
    """Add ``--model``: which linear model.

    Args:
        parser: the subcommand's parser.
        choices: the models the subcommand offers (keys of :data:`MODEL_HELP`).
        default: the default model.
    """
    described = ", ".join(MODEL_HELP.get(c, c) for c in choices)
    parser.add_argument(
        "--model",
        choices=tuple(choices),
        default=default,
        help=f"which linear model: {described} (default {default})",
    )


# --------------------------------------------------------------------------- inputs
def load_helicopter(spec: str) -> Helicopter:
    """A preset by name, else a TOML file by path.

    Args:
        spec: a preset name (``jaxheli presets`` lists them) or the path of a TOML file.

    Returns:
        The helicopter.

    Raises:
        InputError: an unknown preset, a file that cannot be read, or one that does not
            describe a valid helicopter (the message names the file and the field).
    """
    from jaxheli import Helicopter, presets

    names = presets.names()
    if spec in names:
        try:
            return presets.load(spec)
        except (ValueError, TypeError) as exc:  # a broken preset file
            raise InputError(f"preset {spec!r}: {one_line(exc)}") from None
    path = Path(spec)
    looks_like_path = path.suffix.lower() == ".toml" or os.sep in spec or "/" in spec
    if not looks_like_path and not path.exists():
        raise InputError(
            f"unknown preset {spec!r}: available are {', '.join(names)} "
            "(or give the path of a .toml file)"
        )
    try:
        return Helicopter.from_toml(path)
    except FileNotFoundError as exc:
        raise InputError(one_line(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot read helicopter file {spec}: {exc.strerror or exc}") from None
    except (ValueError, TypeError) as exc:
        msg = one_line(exc)
        if str(path) not in msg:
            msg = f"{spec}: {msg}"
        raise InputError(msg) from None


def make_flights(speeds_kt: Sequence[float], density: float, climb_deg: float) -> list[Flight]:
    """Validated :class:`jaxheli.Flight` objects, one per speed.

    Args:
        speeds_kt: the speeds (kt).
        density: air density (kg/m^3).
        climb_deg: flight-path angle (deg, climb positive).

    Returns:
        One flight condition per speed.

    Raises:
        InputError: a density, climb angle or speed outside the model's range (named).
    """
    from jaxheli import KNOT, Flight

    try:
        Flight(speed=0.0, density=density)
    except (ValueError, TypeError) as exc:
        raise InputError(f"--density {density:g}: {one_line(exc)}") from None
    climb = math.radians(climb_deg)
    try:
        Flight(speed=0.0, climb_angle=climb)
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"--climb-angle {climb_deg:g} deg: {one_line(exc)} "
            f"(that is +/-{math.degrees(0.5):.1f} deg)"
        ) from None
    flights = []
    for kt in speeds_kt:
        try:
            flights.append(Flight(speed=kt * KNOT, climb_angle=climb, density=density))
        except (ValueError, TypeError) as exc:
            lo, hi = -30.0 / KNOT, 150.0 / KNOT
            raise InputError(
                f"--speed {kt:g} kt: {one_line(exc)} (that is {lo:.1f} to {hi:.1f} kt)"
            ) from None
    return flights


# --------------------------------------------------------------------------- outputs
def _probe_directory(folder: Path, what: str) -> None:
    """Raise :class:`InputError` unless a file can be created in ``folder`` (or, when it
    does not exist yet, in its nearest existing parent, where it would be created)."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"{what}: {probe} is not a folder")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise InputError(f"{what}: cannot write in {probe}: {exc.strerror or exc}") from None


def check_output_file(path: Path, option: str) -> None:
    """Check before any computation that ``path`` can be written (not a folder, its folder
    writable).

    Args:
        path: the output file.
        option: the option that named it, for the message (``"--output"``).

    Raises:
        InputError: it cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path}: is a folder, expected a file name")
    if path.exists() and not path.is_file():
        raise InputError(f"{option} {path}: exists and is not a regular file")
    _probe_directory(path.parent, f"{option} {path}")


def check_output_dir(path: Path, option: str) -> None:
    """Check before any computation that ``path`` is a folder (or can be made one) that can
    be written.

    Args:
        path: the output folder.
        option: the option that named it, for the message (``"--out"``).

    Raises:
        InputError: it cannot be written.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a folder")
    _probe_directory(path, f"{option} {path}")


# --------------------------------------------------------------------------- validity
def invalid_points_message(codes: dict, what: str = "speed(s)", unit: str = " kt") -> str:
    """One stderr line for the invalid points of a command: how many, and each reason with
    where it occurs.

    Args:
        codes: each point's label (e.g. its speed) to its reason code
            (:mod:`jaxheli.validity`; 0 when valid).
        what: what the points are called (``"speed(s)"``).
        unit: the labels' unit (``" kt"``).

    Returns:
        The line (meant for a command with at least one invalid point).
    """
    from jaxheli import validity

    bad = {k: c for k, c in codes.items() if c}
    reasons = []
    for name, bit in validity.REASONS.items():
        where = [k for k, c in bad.items() if c & bit]
        if where:
            at = ", ".join(f"{k:g}" for k in where)
            label = "trim NOT CONVERGED" if name == "trim_failed" else name
            reasons.append(f"{label} at {at}{unit} ({validity.REASON_TEXT[name]})")
    return (
        f"{PROG}: {len(bad)} of {len(codes)} {what} invalid, results there are not valid: "
        + "; ".join(reasons)
    )


def enable_x64() -> None:
    """The commands compute in float64."""
    import jax

    jax.config.update("jax_enable_x64", True)


CACHE_HELP = (
    "do not keep compiled programs on disk (by default they are kept in $JAXHELI_CACHE_DIR, "
    "else ~/.cache/jaxheli, so a later run does not compile them again; JAXHELI_CACHE=off "
    "turns it off for every command)"
)


def add_cache_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--no-cache`` (every command has it).

    Args:
        parser: the subcommand's parser.
    """
    parser.add_argument("--no-cache", action="store_true", help=CACHE_HELP)


def use_compilation_cache(no_cache: bool) -> None:
    """Turn on JAX's persistent compilation cache for this command (jaxheli's default
    directory), unless ``--no-cache``, ``JAXHELI_CACHE=off`` or the user's own JAX setting
    (``JAX_COMPILATION_CACHE_DIR``) says otherwise; announce each new compilation on stderr."""
    import jax

    from jaxheli import _compile

    _compile.announce_compilations(True)
    if no_cache or os.environ.get("JAXHELI_CACHE", "").strip().lower() in ("0", "off", "no"):
        return
    if jax.config.jax_compilation_cache_dir:  # the user's (or a test's) own choice stands
        return
    try:
        _compile.enable_compilation_cache()
    except OSError as exc:
        print(f"{PROG}: warning: no compilation cache ({one_line(exc)})", file=sys.stderr)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning (a plausibility warning on loading a helicopter, say) as one line on
    stderr, not a source location."""
    print(f"{PROG}: warning: {one_line(message)}", file=sys.stderr)
