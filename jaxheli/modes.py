"""Mode tracking along a sweep and mode names (NumPy only: these are bookkeeping, not
differentiated).

**Tracking.** :func:`track_modes` takes the roots at the points of a sweep (speed, a design
parameter), each row in any order, and reorders every row so that column ``j`` follows one mode
continuously: consecutive rows are matched by a minimum-cost assignment (:func:`assignment`, the
Hungarian algorithm in NumPy) on the squared distance between each new root and the root
predicted by linear extrapolation of its track. A pair that splits into two real roots, or two
real roots that merge into a pair, keeps its two labels.

**Names.** :func:`mode_names` names the modes of a state matrix from the physics that makes
them clear: the size and type of each root and the state content of its eigenvector (each
state scaled to comparable units, see :func:`state_content`). Longitudinal states
``(u, w, q, theta)``: ``"phugoid"`` (the slow speed-pitch oscillation; ``"hover oscillation"``
below ``hover_speed``), ``"short period"`` (a pitch-heave pair), ``"pitch subsidence"``,
``"heave subsidence"`` (``"... divergence"`` when unstable; of two real pitch-heave roots the
one holding more ``w`` is the heave one; in hover the real root of the pitch-surge cubic is the
pitch subsidence) and ``"phugoid (aperiodic)"`` (a speed-dominated real root in forward flight:
the split phugoid). Lateral states ``(v, p, r, phi[, psi])``:
``"Dutch roll"`` (``"lateral hover oscillation"`` in hover), ``"roll subsidence"``,
``"spiral"`` (``"yaw subsidence"`` in hover) and ``"heading"`` (the zero root of ``psi``). A
coupled model (both sets of states) has each mode sorted into longitudinal or lateral by its
content first. Roots the rules do not recognise are named by their dominant state
(``"oscillation (w)"``, ``"real (v)"``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "HOVER_SPEED",
    "LATERAL",
    "LONGITUDINAL",
    "MIN_REFERENCE_SPEED",
    "assignment",
    "mode_names",
    "state_content",
    "track_modes",
]


LONGITUDINAL = ("u", "w", "q", "theta")
LATERAL = ("v", "p", "r", "phi", "psi")
#: Flight speed (m/s) below which the hover names apply.
HOVER_SPEED = 5.0
#: Reference speed (m/s) for the velocity states at and near hover.
MIN_REFERENCE_SPEED = 10.0


# ---------------------------------------------------------------------------------------------
# Assignment and tracking
# ---------------------------------------------------------------------------------------------


def assignment(cost: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost assignment for a square or wide cost matrix (``n <= m``).

    Hungarian algorithm with potentials and shortest augmenting paths, O(n^2 m). A tall
    matrix (``n > m``) is solved transposed.

    Args:
        cost: real cost matrix, shape ``(n, m)``.

    Returns:
        ``(rows, cols)`` as ``scipy.optimize.linear_sum_assignment`` returns them: integer
        arrays of length ``min(n, m)``, ``rows`` ascending (``0..n-1`` for ``n <= m``), row
        ``rows[k]`` assigned to column ``cols[k]``.

    Raises:
        ValueError: the cost matrix has a non-finite entry.
    """
    C = np.asarray(cost, dtype=float)
    transposed = C.shape[0] > C.shape[1]
    if transposed:
        C = C.T
    n, m = C.shape
    if n == 0:
        return np.zeros(0, int), np.zeros(0, int)
    if not np.all(np.isfinite(C)):
        raise ValueError("assignment: the cost matrix must be finite")
    u = np.zeros(n + 1)
    v = np.zeros(m + 1)
    p = np.zeros(m + 1, dtype=int)  # p[j]: row (1-based) assigned to column j; 0 = free
    way = np.zeros(m + 1, dtype=int)
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        minv = np.full(m + 1, np.inf)
        used = np.zeros(m + 1, dtype=bool)
        while True:
            used[j0] = True
            i0 = p[j0]
            cur = C[i0 - 1, :] - u[i0] - v[1:]
            free = ~used[1:]
            better = free & (cur < minv[1:])
            minv[1:][better] = cur[better]
            way[1:][better] = j0
            cand = np.where(free, minv[1:], np.inf)
            j1 = int(np.argmin(cand)) + 1
            delta = cand[j1 - 1]
            u[p[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
    rows, cols = [], []
    for j in range(1, m + 1):
        if p[j]:
            rows.append(p[j] - 1)
            cols.append(j - 1)
    rows, cols = np.asarray(rows), np.asarray(cols)
    if transposed:
        rows, cols = cols, rows
    order = np.argsort(rows)
    return rows[order], cols[order]


def track_modes(
    roots_sweep: ArrayLike, *, extrapolate: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Reorder the roots of a sweep so that each column follows one mode.

    Each step solves a minimum-cost assignment between the new roots and the prediction
    ``2 lambda_k - lambda_(k-1)`` of every track (plain ``lambda_k`` with
    ``extrapolate=False``, and at the second point), so tracks keep their direction through
    crossings; the cost is the squared distance.

    Args:
        roots_sweep: ``(m, n)`` complex, the ``n`` roots at each of ``m`` sweep points, each
            row in any order.
        extrapolate: predict each track linearly from its last two points (else from the
            last one).

    Returns:
        ``(tracked, index)``, both ``(m, n)``, with ``tracked[k, j] = roots_sweep[k,
        index[k, j]]``; row 0 keeps its order.

    Raises:
        ValueError: ``roots_sweep`` is not two-dimensional.
    """
    lam = np.asarray(roots_sweep)
    if lam.ndim != 2:
        raise ValueError(f"track_modes: expected (points, roots), got shape {lam.shape}")
    m, n = lam.shape
    index = np.zeros((m, n), dtype=int)
    tracked = np.zeros_like(lam)
    index[0] = np.arange(n)
    tracked[0] = lam[0]
    for k in range(1, m):
        pred = tracked[k - 1]
        if extrapolate and k >= 2:
            pred = 2 * tracked[k - 1] - tracked[k - 2]
        cost = np.abs(pred[:, None] - lam[k][None, :]) ** 2
        _, cols = assignment(cost)
        index[k] = cols
        tracked[k] = lam[k, cols]
    return tracked, index


# ---------------------------------------------------------------------------------------------
# Mode names
# ---------------------------------------------------------------------------------------------


def state_content(
    lam: ArrayLike,
    vectors: ArrayLike,
    state_names: Sequence[str],
    speed: float,
    scales: ArrayLike | None = None,
) -> np.ndarray:
    """Share of each state in each eigenvector.

    Each component is made comparable first: velocities (``u, w, v``) divided by the
    reference speed ``max(|speed|, 10 m/s)``; rates (``q, p, r``) divided by ``max(|lambda|,
    1e-3)``, which turns them into the attitude they integrate to; attitudes (``theta, phi,
    psi``) as they are. Content is the squared magnitude, normalised.

    Args:
        lam: the roots, complex, shape ``(n_roots,)`` (1/s).
        vectors: the eigenvectors as columns, ``(n_states, n_roots)`` (as ``np.linalg.eig``
            returns them).
        state_names: the name of each state, in the order of the rows of ``vectors``.
        speed: flight speed (m/s), for the reference speed.
        scales: one factor per state (or per root and state), multiplying the component;
            replaces the scaling above.

    Returns:
        ``(n_roots, n_states)``, rows summing to 1 (a zero vector gives a zero row).
    """
    lam = np.asarray(lam)
    V = np.asarray(vectors)
    names = list(state_names)
    if scales is None:
        vref = max(abs(float(speed)), MIN_REFERENCE_SPEED)
        scales = np.ones((len(lam), len(names)))
        rate = 1.0 / np.maximum(np.abs(lam), 1e-3)
        for k, s in enumerate(names):
            if s in ("u", "w", "v"):
                scales[:, k] = 1.0 / vref
            elif s in ("q", "p", "r"):
                scales[:, k] = rate
    else:
        scales = np.broadcast_to(np.asarray(scales, dtype=float), (len(lam), len(names)))
    W = np.abs(V.T) ** 2 * scales**2  # (roots, states)
    tot = W.sum(axis=1, keepdims=True)
    return W / np.where(tot > 0, tot, 1.0)


def _group(content, names, group):
    idx = [names.index(s) for s in group if s in names]
    return content[:, idx].sum(axis=1) if idx else np.zeros(content.shape[0])


def mode_names(
    A: ArrayLike,
    state_names: Sequence[str] = LONGITUDINAL,
    *,
    speed: float,
    hover_speed: float = HOVER_SPEED,
    scales: ArrayLike | None = None,
) -> list[str]:
    """Names of the modes of the state matrix ``A``.

    The names are aligned with :func:`jaxheli.roots` (``A``) (real part descending, then
    imaginary part descending); both members of a conjugate pair get the same name. See the
    module docstring for the names and rules.

    Args:
        A: real state matrix, ``(n, n)`` (1/s).
        state_names: which state is which: the longitudinal ``(u, w, q, theta)`` by default;
            lateral ``(v, p, r, phi[, psi])``; or both, in any order, for a coupled model.
        speed: flight speed (m/s): sets the reference velocity and chooses hover names below
            ``hover_speed``.
        hover_speed: speed (m/s) below which the hover names apply.
        scales: state scaling of :func:`state_content`, replacing its default.

    Returns:
        One name a root, ``n`` in all.

    Raises:
        ValueError: ``A`` is not square with one row per state name.
    """
    A = np.asarray(A, dtype=float)
    names = list(state_names)
    if A.shape != (len(names), len(names)):
        raise ValueError(f"mode_names: A is {A.shape} but there are {len(names)} state names")
    lam, V = np.linalg.eig(A)
    order = np.lexsort((-lam.imag, -lam.real))
    lam, V = lam[order], V[:, order]
    content = state_content(lam, V, names, speed, scales)
    hover = abs(float(speed)) < hover_speed
    has_lon = any(s in names for s in ("u", "w", "q", "theta"))
    has_lat = any(s in names for s in ("v", "p", "r", "phi", "psi"))
    lon_share = _group(content, names, LONGITUDINAL)
    lat_share = _group(content, names, LATERAL)
    if has_lon and has_lat:
        is_lon = _split_coupled(A, lam, names, lon_share, lat_share)
    else:
        is_lon = np.full(len(lam), has_lon)
    out = [""] * len(lam)
    scale = max(np.max(np.abs(lam)), 1e-300)
    sel = np.flatnonzero(is_lon)
    if sel.size:
        for i, s in zip(sel, _longitudinal(lam[sel], content[sel], names, hover), strict=True):
            out[i] = s
    sel = np.flatnonzero(~is_lon)
    if sel.size:
        lat = _lateral(lam[sel], content[sel], names, hover, scale)
        for i, s in zip(sel, lat, strict=True):
            out[i] = s
    return out


def _split_coupled(A, lam, names, lon_share, lat_share) -> np.ndarray:
    """Which roots of a coupled model are longitudinal: each root is matched (minimum-cost
    assignment) to a root of the uncoupled longitudinal or lateral block of ``A``, the cost
    being the relative distance between the two plus the content the root's eigenvector has
    outside that block's states. Eigenvector content alone misfiles slow modes of a strongly
    coupled rotorcraft (the UH-60A's phugoid holds as much roll and yaw as speed and pitch)."""
    lon_idx = [k for k, s in enumerate(names) if s in LONGITUDINAL]
    lat_idx = [k for k, s in enumerate(names) if s in LATERAL]
    sub = [np.linalg.eigvals(A[np.ix_(idx, idx)]) for idx in (lon_idx, lat_idx)]
    mu = np.concatenate(sub)
    group_is_lon = np.arange(len(mu)) < len(sub[0])
    rel = np.abs(lam[:, None] - mu[None, :]) ** 2 / (
        np.abs(lam[:, None]) ** 2 + np.abs(mu[None, :]) ** 2 + 1e-12
    )
    outside = np.where(group_is_lon[None, :], lat_share[:, None], lon_share[:, None])
    rows, cols = assignment(rel + outside)
    is_lon = np.zeros(len(lam), bool)
    is_lon[rows] = group_is_lon[cols]
    return is_lon


def _pairs(lam):
    """Indices of the upper members of complex pairs and of real roots."""
    upper = [i for i, z in enumerate(lam) if z.imag > 0]
    real = [i for i, z in enumerate(lam) if z.imag == 0]
    return upper, real


def _partner(lam, i):
    d = np.abs(lam - np.conj(lam[i]))
    d[i] = np.inf
    return int(np.argmin(d))


def _dominant(content, names, i):
    return names[int(np.argmax(content[i]))]


def _longitudinal(lam, content, names, hover):
    n = len(lam)
    out = [""] * n
    speed_c = _group(content, names, ("u",))
    heave_c = _group(content, names, ("w",))
    pitch_c = _group(content, names, ("q", "theta"))
    upper, real = _pairs(lam)
    # Complex pairs: the one with most speed content is the phugoid (hover oscillation); a pair
    # with more pitch+heave than speed content is the short period.
    phugoid = None
    if upper:
        cand = max(upper, key=lambda i: (speed_c[i], -abs(lam[i])))
        if speed_c[cand] >= 0.5 * heave_c[cand] or len(upper) > 1:
            phugoid = cand
    for i in upper:
        if i == phugoid:
            name = "hover oscillation" if hover else "phugoid"
        elif heave_c[i] + pitch_c[i] >= speed_c[i]:
            name = "short period"
        else:
            name = f"oscillation ({_dominant(content, names, i)})"
        out[i] = out[_partner(lam, i)] = name
    # Real roots: speed-dominated ones are the split phugoid in forward flight; in hover the
    # real root of the pitch-surge cubic is the pitch subsidence. Of the others the more heave
    # (w) the root holds, the more it is the heave subsidence; two of them share the names.
    cands = []
    for i in real:
        if not hover and speed_c[i] > max(heave_c[i], pitch_c[i]):
            out[i] = "phugoid (aperiodic)"
        else:
            cands.append(i)
    heave_share = {i: heave_c[i] / max(heave_c[i] + pitch_c[i] + speed_c[i], 1e-300) for i in cands}
    if len(cands) == 2:
        heave = max(cands, key=lambda i: heave_share[i])
        kinds = {i: "heave" if i == heave else "pitch" for i in cands}
    else:
        kinds = {i: "heave" if heave_share[i] >= 0.5 else "pitch" for i in cands}
    for i in cands:
        grow = lam[i].real > 0
        out[i] = f"{kinds[i]} {'divergence' if grow else 'subsidence'}"
    return out


def _lateral(lam, content, names, hover, scale):
    n = len(lam)
    out = [""] * n
    sway_c = _group(content, names, ("v",))
    roll_c = _group(content, names, ("p", "phi"))
    yaw_c = _group(content, names, ("r",))
    head_c = _group(content, names, ("psi",))
    upper, real = _pairs(lam)
    for i in upper:
        if hover and roll_c[i] + sway_c[i] >= yaw_c[i]:
            name = "lateral hover oscillation"
        elif yaw_c[i] + sway_c[i] + head_c[i] >= roll_c[i] or not hover:
            name = "Dutch roll"
        else:
            name = f"oscillation ({_dominant(content, names, i)})"
        out[i] = out[_partner(lam, i)] = name
    rest = []
    for i in real:
        if abs(lam[i]) <= 1e-6 * scale and head_c[i] >= 0.5:
            out[i] = "heading"
        else:
            rest.append(i)
    # Roll subsidence: the fastest real root with roll content leading.
    roll = [i for i in rest if roll_c[i] >= max(yaw_c[i], sway_c[i])]
    if roll:
        i = max(roll, key=lambda i: abs(lam[i]))
        out[i] = "roll subsidence" if lam[i].real < 0 else "roll divergence"
        rest.remove(i)
    if rest:
        if hover:
            i = max(rest, key=lambda i: yaw_c[i])
            out[i] = "yaw subsidence" if lam[i].real < 0 else "yaw divergence"
        else:
            i = min(rest, key=lambda i: abs(lam[i]))
            out[i] = "spiral"
        rest.remove(i)
    for i in rest:
        out[i] = f"real ({_dominant(content, names, i)})"
    return out
