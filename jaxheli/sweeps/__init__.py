"""Sweeps at scale: any function of (helicopter, flight) over many design points.

:func:`sweep` evaluates ``fn(heli, flight) -> pytree of arrays`` (roots, derivatives, margins, a
user's own function) over a grid, a random sample or a Latin hypercube of named parameters
(dotted paths of :func:`jaxheli.with_params`, plus ``flight.speed``, ``flight.climb_angle``,
``flight.density``) and speeds. The points are evaluated by one compiled
``jax.jit(jax.vmap(fn))`` program in chunks of a fixed size (the last chunk padded), so memory
stays bounded for any number of points and one compilation serves every chunk; results come
back as NumPy arrays with named axes (:class:`SweepResult`).

The compiled program takes the helicopter's and the flight's leaves as one base vector and,
per point, only the values of the leaves the swept parameters touch (derived parameters such as
``tailplane.volume_ratio`` are converted to stored leaves on the host by ``with_params``), padded
to at least four columns. A sweep that fits in one chunk runs a program that takes which leaves
are swept as an argument, so it serves every small sweep of the same function over up to four
parameters (speed included) of helicopters of the same layout (blade count, rotation direction
and name are static): only the chunk size, the number of parameters (by powers of two) and the
devices recompile. A sweep of several chunks, where run time dominates, compiles a program
specialised to its swept leaves (``info["specialised"]``): only those vary along the batch, so
what depends on the others alone is computed once per chunk, not once per point
(``benchmarks/sweep.py`` measures the gain). The two agree to rounding. Chunk sizes are powers
of two (times the number of devices), at least :data:`MIN_CHUNK` when the budget allows, so
small sweeps share one, and on a CPU at most :data:`CPU_MAX_CHUNK` per device.

**Validity.** Every point gets a reason code, computed inside the compiled program
(:func:`jaxheli.validity.point_code`: failed trim, non-finite output, advance ratio beyond 0.5
or 1, roots faster than the flap regressing mode, parameters outside their ranges);
``SweepResult.valid`` is ``reasons == 0``, ``reason_counts()`` counts each reason,
``invalid_points()`` says where, and ``checked=True`` raises
:class:`jaxheli.validity.InvalidPointError` at the first invalid point.

**Memory.** ``memory_budget_bytes`` bounds what the sweep itself allocates: the result arrays
(``n_points x`` the output bytes of one point) plus, for the chunks in flight, their inputs,
outputs and XLA temporaries (:func:`chunk_bytes_per_point`). The chunk size is the largest power
of two (times the number of devices) that fits. The temporaries per point are first guessed
(:data:`TEMP_BYTES_PER_POINT`, or the value measured by an earlier sweep of the same function),
then measured from the compiled program (``compiled.memory_analysis()``); when the measurement
shows the chunk does not fit, the chunk is made smaller and recompiled. The Python interpreter,
JAX and the XLA compiler (a few hundred MB while compiling) and a few tens of MB of runtime
overhead come on top of the budget.

**Devices.** The batch axis is split over all devices of ``jax.devices()`` (or ``devices=``)
with a one-dimensional :class:`jax.sharding.Mesh` (axis ``"batch"``), inputs placed with
:class:`jax.sharding.NamedSharding` and the per-device work written with :func:`jax.shard_map`.
On one CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=4`` (set before JAX starts)
gives four host devices. For several hosts, start every process with the same script and::

    import jax
    jax.distributed.initialize()  # coordinator address, process count and id from the
                                  # cluster environment (SLURM, Open MPI...) or as arguments:
    # jax.distributed.initialize("host0:1234", num_processes=2, process_id=int(os.environ["ID"]))
    result = jaxheli.sweep(fn, heli, params, speeds, mode="lhs", n=10**8, seed=1)

Every process must call ``sweep`` with the same arguments (and seed): each builds the same
list of points, feeds the shards of its own devices (``jax.make_array_from_callback``), and
receives all results (``multihost_utils.process_allgather``); write files from process 0 only
(``jax.process_index() == 0``).
"""

from jaxheli.sweeps._planning import CPU_MAX_CHUNK as CPU_MAX_CHUNK
from jaxheli.sweeps._planning import DEFAULT_MEMORY_BUDGET as DEFAULT_MEMORY_BUDGET
from jaxheli.sweeps._planning import MIN_CHUNK as MIN_CHUNK
from jaxheli.sweeps._planning import PIPELINE_DEPTH as PIPELINE_DEPTH
from jaxheli.sweeps._planning import TEMP_BYTES_PER_POINT as TEMP_BYTES_PER_POINT
from jaxheli.sweeps._planning import choose_chunk_size as choose_chunk_size
from jaxheli.sweeps._planning import chunk_bytes_per_point as chunk_bytes_per_point
from jaxheli.sweeps._points import FLIGHT_PATHS as FLIGHT_PATHS
from jaxheli.sweeps._points import MODES as MODES
from jaxheli.sweeps._points import POINT_AXIS as POINT_AXIS
from jaxheli.sweeps._points import SPEED_AXIS as SPEED_AXIS
from jaxheli.sweeps._points import check_params as check_params
from jaxheli.sweeps._points import make_points as make_points
from jaxheli.sweeps._program import clear_cache as clear_cache
from jaxheli.sweeps._results import SweepResult as SweepResult
from jaxheli.sweeps._sweep import sweep as sweep

__all__ = [
    "CPU_MAX_CHUNK",
    "DEFAULT_MEMORY_BUDGET",
    "FLIGHT_PATHS",
    "MIN_CHUNK",
    "MODES",
    "PIPELINE_DEPTH",
    "POINT_AXIS",
    "SPEED_AXIS",
    "SweepResult",
    "TEMP_BYTES_PER_POINT",
    "check_params",
    "choose_chunk_size",
    "chunk_bytes_per_point",
    "clear_cache",
    "make_points",
    "sweep",
]
