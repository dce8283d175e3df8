"""Planning a sweep's chunks: the memory a point needs in flight and the chunk size that fits
the budget."""

from __future__ import annotations

import math

import jax
import numpy as np

#: Default memory budget of a sweep (bytes): results plus the chunks in flight.
DEFAULT_MEMORY_BUDGET = 1 << 30


#: Guess of the XLA temporaries per point before a program has been measured (bytes): a margin
#: over what the longitudinal pipeline (trim, derivatives, two sets of roots) needs, less than
#: half of it.
TEMP_BYTES_PER_POINT = 16 * 1024


#: Smallest chunk the budget rule picks (points), so that small sweeps share one compilation.
MIN_CHUNK = 256


#: Largest chunk per device on a CPU (points). On a CPU the throughput of the longitudinal
#: roots stops growing from a few thousand points a chunk and falls for much larger chunks,
#: whose temporaries outgrow the caches (``benchmarks/sweep.py`` measures the throughput).
#: GPUs want large batches: no cap there.
CPU_MAX_CHUNK = 8192


#: Chunks in flight at once: the next chunk is dispatched before the last one is copied back.
PIPELINE_DEPTH = 2


# ------------------------------------------------------------------------------- chunking
def _nbytes_per_point(tree) -> int:
    return int(sum(np.dtype(x.dtype).itemsize * math.prod(x.shape) for x in jax.tree.leaves(tree)))


def chunk_bytes_per_point(in_bytes: int, out_bytes: int, temp_bytes: int, n_params: int = 1) -> int:
    """Bytes one point of a chunk needs while in flight.

    Device inputs, outputs and XLA temporaries of :data:`PIPELINE_DEPTH` chunks (the next
    chunk is dispatched before the last is copied back), the host copy of its inputs, and the
    host's transient index and per-parameter arrays (8 bytes each: 2 + 3 per swept parameter).

    Args:
        in_bytes: the inputs of one point (bytes).
        out_bytes: the outputs of one point (bytes).
        temp_bytes: the XLA temporaries of one point (bytes).
        n_params: the number of swept parameters.

    Returns:
        The bytes per point.
    """
    device = PIPELINE_DEPTH * (temp_bytes + in_bytes + out_bytes)
    return int(device + in_bytes + 8 * (2 + 3 * n_params))


def choose_chunk_size(
    n_points: int,
    per_point_bytes: int,
    budget_bytes: int,
    n_devices: int = 1,
    max_per_device: int | None = None,
) -> int:
    """The chunk size for ``n_points`` points of ``per_point_bytes`` each within ``budget_bytes``.

    ``n_devices`` times a power of two, at most the budget allows, at most what ``n_points``
    needs (but at least :data:`MIN_CHUNK` when the budget allows), at most
    ``max_per_device`` per device when given.

    Args:
        n_points: the number of points of the sweep.
        per_point_bytes: what one point needs in flight (:func:`chunk_bytes_per_point`).
        budget_bytes: the memory budget for the chunks (bytes).
        n_devices: the devices the batch axis is split over.
        max_per_device: a cap per device (:data:`CPU_MAX_CHUNK` on CPUs); ``None``: none.

    Returns:
        The chunk size (points), a multiple of ``n_devices``.

    Raises:
        ValueError: the budget does not hold one point on each device.
    """
    per_dev_fit = budget_bytes // max(per_point_bytes * n_devices, 1)
    if per_dev_fit < 1:
        raise ValueError(
            f"sweep: memory budget {budget_bytes:,} bytes is too small for one point on each of "
            f"{n_devices} device(s) ({per_point_bytes:,} bytes per point)"
        )
    if max_per_device is not None:
        per_dev_fit = min(per_dev_fit, max(int(max_per_device), 1))
    fit = 1 << (int(per_dev_fit).bit_length() - 1)  # power of two <= per_dev_fit
    need = max(math.ceil(n_points / n_devices), math.ceil(MIN_CHUNK / n_devices), 1)
    need = 1 << (need - 1).bit_length()  # power of two >= need
    return n_devices * min(fit, need)
