"""Root loci and stability maps with matplotlib (the ``plot`` extra, imported lazily).

* :func:`track_roots`: order the roots of each step of a sweep so that each column follows one
  mode continuously (a minimal nearest-continuation matcher; see its docstring).
* :func:`root_locus`: real part against imaginary part, points labelled by the swept value
  (advance ratio mu in Bramwell's Fig. 5.12), and :func:`damping_frequency`: damping ratio and
  natural frequency against speed or any swept parameter.
* :func:`stability_map`: the spectral abscissa or the minimum damping ratio over two design
  parameters, as a filled contour map with the stability boundary (the zero contour) drawn.
* :func:`fig5_12`: reproduces Bramwell's Fig. 5.12 (hingeless helicopter with and without
  tailplane, mu 0.1-0.35, non-dimensional roots) and writes it where the caller says;
  ``python -m jaxheli.plot [PATH]`` writes ``PATH`` (default ``fig5_12.png`` in the current
  folder; the repository's copy is ``docs/fig5_12.png``).

Figures are built with :class:`matplotlib.figure.Figure` (no pyplot, no GUI backend) and
written atomically (:func:`save_figure`).
"""

from __future__ import annotations

import dataclasses
import io
import itertools
import sys
from pathlib import Path

import numpy as np

#: Advance ratios labelled in Bramwell's Fig. 5.12.
FIG5_12_LABELS = (0.1, 0.2, 0.3, 0.35)
#: Extent of the axes of Bramwell's Fig. 5.12: (re_min, re_max), (im_min, im_max).
FIG5_12_WINDOW = ((-0.6, 1.0), (-0.6, 0.8))
#: Default output of ``python -m jaxheli.plot``: in the current folder.
FIG5_12_FILE = "fig5_12.png"
FORMATS = (".png", ".svg", ".pdf")
METRICS = ("abscissa", "damping")


def install_hint(extra: str = "plot") -> str:
    """The command that installs the ``extra`` dependencies: ``pip install -e ".[plot]"`` in
    the source folder when jaxheli runs from a source checkout (a ``pyproject.toml`` beside
    the package), ``pip install 'jaxheli[plot]'`` otherwise."""
    root = Path(__file__).resolve().parents[1]
    pyproject = root / "pyproject.toml"
    try:
        source = pyproject.is_file() and 'name = "jaxheli"' in pyproject.read_text()
    except OSError:
        source = False
    if source:
        return f'pip install -e ".[{extra}]" (in {root})'
    return f"pip install 'jaxheli[{extra}]'"


def _mpl():
    try:
        import matplotlib
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError(f"jaxheli.plot needs matplotlib: {install_hint()}") from None
    return matplotlib, Figure


# ------------------------------------------------------------------------------- tracking
def track_roots(lam, max_exhaustive: int = 6) -> np.ndarray:
    """Reorder the roots ``lam`` (``(steps, n)``, complex) along the first axis so that column
    ``j`` follows one mode: at each step the permutation that minimises the summed distance
    to a linear prediction from the two previous steps (the previous step alone at the start)
    is chosen, by trying all permutations for ``n <= max_exhaustive`` and greedily above.
    Rows holding a non-finite root are kept as NaN and skipped for the prediction.

    Uses :func:`jaxheli.modes.track_modes` (minimum-cost assignment on the squared distance to
    the same prediction) on the finite rows when that module is present; the matcher here is
    the fallback.
    """
    lam = np.asarray(lam, dtype=complex)
    if lam.ndim != 2:
        raise ValueError(f"track_roots: expected roots of shape (steps, n), got {lam.shape}")
    steps, n = lam.shape
    out = np.full_like(lam, np.nan)
    track_modes = _modes_tracker()
    if track_modes is not None:
        ok = np.all(np.isfinite(lam), axis=1)
        if ok.any():
            out[ok] = track_modes(lam[ok])[0]
        return out
    perms = np.array(list(itertools.permutations(range(n)))) if n <= max_exhaustive else None
    history: list[np.ndarray] = []
    for s in range(steps):
        row = lam[s]
        if not np.all(np.isfinite(row)):
            continue
        if not history:
            out[s] = row
            history.append(row)
            continue
        pred = history[-1] if len(history) < 2 else 2 * history[-1] - history[-2]
        if perms is not None:
            cost = np.abs(row[perms] - pred[None, :]).sum(axis=1)
            # prefer the plain nearest match to the last step when the prediction ties
            cost += 1e-9 * np.abs(row[perms] - history[-1][None, :]).sum(axis=1)
            order = perms[int(np.argmin(cost))]
        else:
            order = _greedy_match(row, pred)
        out[s] = row[order]
        history.append(out[s])
    return out


def _modes_tracker():
    try:
        from jaxheli.modes import track_modes
    except ImportError:
        return None
    return track_modes


def mode_labels(row, A, state_names, speed: float) -> list[str] | None:
    """Names of the modes in ``row`` (one tracked row of roots of ``A``, 1/s) from
    :func:`jaxheli.modes.mode_names`, or None where that is not available."""
    try:
        from jaxheli.modes import mode_names

        names = mode_names(np.asarray(A, float), state_names, speed=float(speed))
    except Exception:  # noqa: BLE001 - names are a nicety; modes may be missing or partial
        return None
    lam = np.linalg.eigvals(np.asarray(A, float))
    lam = lam[np.lexsort((-lam.imag, -lam.real))]
    row = np.asarray(row, complex)
    if not np.all(np.isfinite(row)) or len(row) != len(lam):
        return None
    return [names[int(np.argmin(np.abs(lam - z)))] for z in row]


def _greedy_match(row, pred):
    n = len(row)
    d = np.abs(row[None, :] - pred[:, None])
    order = np.empty(n, int)
    free_r, free_p = set(range(n)), set(range(n))
    for flat in np.argsort(d, axis=None):
        p, r = divmod(int(flat), n)
        if p in free_p and r in free_r:
            order[p] = r
            free_p.discard(p)
            free_r.discard(r)
    return order


# ------------------------------------------------------------------------------- metrics
def damping_ratio(lam) -> np.ndarray:
    """``-Re/|lambda|`` (0 at lambda = 0), NumPy version of :func:`jaxheli.damping_ratio`."""
    lam = np.asarray(lam)
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)


def stability_metric(lam, metric: str = "abscissa") -> np.ndarray:
    """``"abscissa"``: the spectral abscissa ``max Re(lambda)`` (> 0 unstable);
    ``"damping"``: the smallest damping ratio (< 0 unstable). Over the last axis."""
    lam = np.asarray(lam)
    if metric == "abscissa":
        return np.max(lam.real, axis=-1)
    if metric == "damping":
        return np.min(damping_ratio(lam), axis=-1)
    raise ValueError(f"unknown stability metric {metric!r}: expected one of {METRICS}")


def param_label(path: str) -> str:
    """``"rotor.hub_stiffness (N m/rad)"`` from the parameter's metadata."""
    from jaxheli.model._flight import Flight
    from jaxheli.model._helicopter import PART_TYPES

    units = {"speed": "m/s", "tailplane.volume_ratio": "-", "rotor.lambda_beta": "-", "mu": "-"}
    sec, _, key = path.partition(".")
    typ = Flight if sec == "flight" else PART_TYPES.get(sec)
    if typ is not None:
        for f in dataclasses.fields(typ):
            if f.name == key and "unit" in f.metadata:
                units[path] = f.metadata["unit"]
    unit = units.get(path)
    return f"{path} ({unit})" if unit else path


# ------------------------------------------------------------------------------- drawing
def _style_axes(ax, xlabel, ylabel):
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.axvline(0.0, color="0.3", lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, color="0.9", lw=0.6)


def root_locus(
    ax,
    lam,
    values,
    *,
    label_values=None,
    label_format: str = "{:g}",
    color=None,
    name: str | None = None,
    track: bool = True,
    xlabel: str = r"$\lambda_{re}$",
    ylabel: str = r"$\lambda_{im}$",
):
    """Draw a root locus on ``ax`` in the style of Bramwell's Fig. 5.12.

    ``lam``: roots ``(steps, n)`` along the swept ``values`` ``(steps,)``; each mode is drawn
    as a line (tracked with :func:`track_roots` unless ``track=False``), with dots and text
    labels at ``label_values`` (default: the first, last and a few between), labelled with
    ``label_format``. Only roots in the upper half plane (and real roots) are labelled, so a
    conjugate pair gets one label. Returns the tracked roots.
    """
    lam = np.asarray(lam, dtype=complex)
    values = np.asarray(values, dtype=float)
    if lam.ndim != 2 or lam.shape[0] != values.shape[0]:
        raise ValueError(f"root_locus: roots {lam.shape} do not match values {values.shape}")
    tr = track_roots(lam) if track else lam
    if label_values is None:
        label_values = values[np.unique(np.linspace(0, len(values) - 1, 5).round().astype(int))]
    colors = [color or f"C{j % 10}" for j in range(tr.shape[1])]
    for j in range(tr.shape[1]):
        (line,) = ax.plot(tr[:, j].real, tr[:, j].imag, "-", color=colors[j], lw=1.4)
        if name is not None and j == 0:
            line.set_label(name)
    finite_im = tr.imag[np.isfinite(tr.imag)]
    span = max(float(np.ptp(finite_im)) if finite_im.size else 0.0, 1e-12)
    for v in label_values:
        hit = np.flatnonzero(np.isclose(values, v, rtol=1e-9, atol=1e-12))
        if not hit.size:
            continue
        for j, z in enumerate(tr[hit[0]]):
            if not np.isfinite(z):
                continue
            ax.plot(z.real, z.imag, "o", color=colors[j], ms=3.5)
            if z.imag < -1e-12:
                continue
            ax.annotate(
                label_format.format(v),
                (z.real, z.imag),
                xytext=(3, 3 if z.imag > 1e-3 * span else -9),
                textcoords="offset points",
                fontsize=7,
                color=colors[j],
            )
    _style_axes(ax, xlabel, ylabel)
    return tr


def _upper_branches(tr):
    """Indices of the tracked branches to draw once: all but the lower member of a pair."""
    keep = []
    for j in range(tr.shape[1]):
        im = tr[:, j].imag
        im = im[np.isfinite(im)]
        if not im.size or np.mean(im >= -1e-12) >= 0.5:
            keep.append(j)
    return keep


def damping_frequency(axes, lam, x, *, xlabel: str = "speed (kt)", tracked=False, names=None):
    """Damping ratio (``axes[0]``) and natural frequency (``axes[1]``) of each mode against
    ``x``. A conjugate pair is drawn once; ``names`` (one per column of the tracked roots) label
    the modes in the legend."""
    lam = np.asarray(lam, dtype=complex)
    tr = lam if tracked else track_roots(lam)
    x = np.asarray(x, dtype=float)
    ax_z, ax_w = axes
    upper = _upper_branches(tr)
    zeta, wn = damping_ratio(tr), np.abs(tr)
    for k, j in enumerate(upper):
        label = names[j] if names is not None and j < len(names) else f"mode {k + 1}"
        ax_z.plot(x, zeta[:, j], "-", lw=1.4, color=f"C{j % 10}", label=label)
        ax_w.plot(x, wn[:, j], "-", lw=1.4, color=f"C{j % 10}")
    for j in range(tr.shape[1]):
        if j in upper:
            continue
        # the lower member of a pair: drawn (dashed) only where it is a real root of its own
        real = np.abs(tr[:, j].imag) <= 1e-12
        ax_z.plot(x, np.where(real, zeta[:, j], np.nan), "--", lw=1.2, color=f"C{j % 10}")
        ax_w.plot(x, np.where(real, wn[:, j], np.nan), "--", lw=1.2, color=f"C{j % 10}")
    ax_z.axhline(0.0, color="k", lw=1.0)
    ax_z.set_ylabel(r"damping ratio $\zeta$")
    ax_w.set_ylabel(r"natural frequency $|\lambda|$")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.grid(True, color="0.9", lw=0.6)
    ax_z.legend(fontsize=7, loc="best")
    return tr


def stability_map(
    ax,
    x,
    y,
    metric_values,
    *,
    metric: str = "abscissa",
    xlabel: str = "",
    ylabel: str = "",
    levels: int = 16,
    colorbar: bool = True,
):
    """Filled contours of ``metric_values`` (``(len(x), len(y))``) over ``x`` and ``y``, with
    the stability boundary (the zero contour, drawn thick black) when it lies in the map.
    Non-finite values (invalid points) are left blank. Returns the boundary contour set or
    None."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    z = np.ma.masked_invalid(np.asarray(metric_values, float)).T
    if z.shape != (len(y), len(x)):
        raise ValueError(f"stability_map: values {z.T.shape} do not match ({len(x)}, {len(y)})")
    fill = None
    if z.count() and np.ptp(z.compressed()) > 0:
        vmax = np.max(np.abs(z.compressed()))
        half = max(levels // 2, 1)  # zero is a level edge
        fill = ax.contourf(x, y, z, levels=np.linspace(-vmax, vmax, 2 * half + 1), cmap="RdBu_r")
    boundary = None
    if z.count() and z.min() < 0.0 < z.max():
        boundary = ax.contour(x, y, z, levels=[0.0], colors="k", linewidths=2.0)
        ax.clabel(boundary, fmt={0.0: "stability boundary"}, fontsize=7)
    if metric == "damping":
        # For the damping map red is unstable (negative damping): flip the colours.
        if fill is not None:
            fill.set_cmap("RdBu")
        title = r"minimum damping ratio $\zeta_{min}$ (< 0 unstable)"
    else:
        title = r"spectral abscissa max Re($\lambda$) (> 0 unstable)"
    if fill is not None and colorbar:
        ax.figure.colorbar(fill, ax=ax, label=title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return boundary


def save_figure(fig, path, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix: .png, .svg, .pdf) atomically."""
    from jaxheli.io import atomic_write_bytes

    path = Path(path)
    fmt = path.suffix.lower()
    if fmt not in FORMATS:
        raise ValueError(f"{path}: unknown figure format {fmt!r}, expected one of {FORMATS}")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt[1:], dpi=dpi, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())
    return path


def new_figure(figsize=(7.0, 5.0)):
    _, Figure = _mpl()
    return Figure(figsize=figsize, layout="constrained")


# ------------------------------------------------------------------------------- composites
def locus_figure(
    lam,
    x,
    *,
    x_label: str = "speed (kt)",
    label_values=None,
    label_format: str = "{:g}",
    title: str = "",
    kind: str = "both",
    nondimensional: bool = False,
    names=None,
    tracked: bool = False,
):
    """A figure: the root locus (``kind="locus"``), damping and frequency against ``x``
    (``"damping"``), or both side by side (``"both"``). ``names``: one per column of the tracked
    roots (``tracked=True``: ``lam`` is tracked already)."""
    if kind not in ("locus", "damping", "both"):
        raise ValueError(f"unknown kind {kind!r}: expected locus, damping or both")
    fig = new_figure((11.0, 5.0) if kind == "both" else (6.5, 5.0))
    re = r"$\hat\lambda_{re}$" if nondimensional else r"Re $\lambda$ (1/s)"
    im = r"$\hat\lambda_{im}$" if nondimensional else r"Im $\lambda$ (rad/s)"
    if kind == "both":
        grid = fig.add_gridspec(2, 2, width_ratios=(1.3, 1.0))
        ax_l = fig.add_subplot(grid[:, 0])
        ax_d = (fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1]))
    elif kind == "locus":
        ax_l, ax_d = fig.add_subplot(1, 1, 1), None
    else:
        ax_l, ax_d = None, (fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2))
    tr = np.asarray(lam, complex) if tracked else track_roots(lam)
    if ax_l is not None:
        root_locus(
            ax_l,
            tr,
            x,
            label_values=label_values,
            label_format=label_format,
            track=False,
            xlabel=re,
            ylabel=im,
        )
        ax_l.set_title(f"root locus, labelled by {x_label}", fontsize=9)
    if ax_d is not None:
        damping_frequency(ax_d, tr, x, xlabel=x_label, tracked=True, names=names)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def fig5_12(path=None, *, preset: str = "generic_hingeless", mus=None, sweep_kw=None):
    """Reproduce Bramwell's Fig. 5.12 with ``preset`` and write it to ``path`` (None: do not
    write).

    Non-dimensional longitudinal roots ``lambda_hat`` (of ``A_hat``) over mu 0.1-0.35 of the
    helicopter as given (with its tailplane) and with ``tailplane.volume_ratio = 0``, one
    :func:`jaxheli.sweep` over (volume ratio x speed). Returns a dict with ``mu``, the roots
    ``with_tailplane`` and ``without_tailplane`` (``(len(mu), 4)``, tracked), ``valid`` and the
    ``figure``.
    """
    import jaxheli
    from jaxheli.pipelines import longitudinal_roots
    from jaxheli.sweeps._sweep import sweep

    heli = jaxheli.presets.load(preset)
    mus = np.round(np.linspace(0.1, 0.35, 51), 12) if mus is None else np.asarray(mus, float)
    tip = float(heli.rotor.omega * heli.rotor.radius)
    vt = float(heli.volume_ratio)
    res = sweep(
        longitudinal_roots,
        heli,
        {"tailplane.volume_ratio": [vt, 0.0]},
        speeds=mus * tip,
        **(sweep_kw or {}),
    )
    lam = res["roots_hat"]
    with_t, without = track_roots(lam[0]), track_roots(lam[1])
    fig = new_figure((12.0, 5.5))
    labels = [m for m in FIG5_12_LABELS if np.any(np.isclose(mus, m))]
    panels = fig.subplots(1, 2, width_ratios=(1.25, 1.0))
    for ax in panels:
        root_locus(ax, with_t, mus, label_values=labels, color="C0", track=False,
                   name=f"{heli.name} with tailplane ($V_T$ = {vt:.3g})",
                   xlabel=r"$\hat\lambda_{re}$", ylabel=r"$\hat\lambda_{im}$")  # fmt: skip
        root_locus(ax, without, mus, label_values=labels, color="C3", track=False,
                   name=f"{heli.name} without tailplane",
                   xlabel=r"$\hat\lambda_{re}$", ylabel=r"$\hat\lambda_{im}$")  # fmt: skip
    panels[0].set_title("all four roots", fontsize=9)
    panels[0].legend(fontsize=8, loc="lower left")
    near = np.concatenate([with_t.ravel(), without.ravel()])
    near = near[np.isfinite(near) & (near.real > -1.0) & (np.abs(near.imag) < 1.0)]
    if not near.size:
        near = np.zeros(1, complex)
    x0, x1 = min(-0.7, near.real.min() - 0.1), max(1.1, near.real.max() + 0.15)
    y0, y1 = min(-0.7, near.imag.min() - 0.1), max(0.9, near.imag.max() + 0.1)
    panels[1].set_xlim(x0, x1)
    panels[1].set_ylim(y0, y1)
    (x_b0, x_b1), (y_b0, y_b1) = FIG5_12_WINDOW
    panels[1].plot([x_b0, x_b1, x_b1, x_b0, x_b0], [y_b0, y_b0, y_b1, y_b1, y_b0], "--",
                   color="0.5", lw=0.8, label="extent of Bramwell's axes")  # fmt: skip
    panels[1].legend(fontsize=8, loc="upper right")
    panels[1].set_title("near the origin", fontsize=9)
    fig.suptitle(
        "Stability roots of a helicopter with hingeless blades (after Bramwell Fig. 5.12): "
        r"non-dimensional longitudinal roots $\hat\lambda = \hat t\,\lambda$, "
        r"labelled by $\mu$",
        fontsize=10,
    )
    if path is not None:
        save_figure(fig, path)
    return {
        "mu": mus,
        "with_tailplane": with_t,
        "without_tailplane": without,
        "valid": res.valid,
        "n_invalid": res.n_invalid,
        "volume_ratio": vt,
        "figure": fig,
        "path": None if path is None else Path(path),
    }


def main(argv=None) -> int:
    """``python -m jaxheli.plot [PATH]``: draw Fig. 5.12 into ``PATH`` (default
    ``fig5_12.png`` in the current folder)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    argv = sys.argv[1:] if argv is None else argv
    out = fig5_12(argv[0] if argv else FIG5_12_FILE)
    print(f"wrote {out['path']} ({out['n_invalid']} invalid points)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
