"""One process of the two-process sweep in tests/test_multihost.py (two host devices each).

Usage: python _multihost_worker.py PROCESS_ID PORT OUT.npy. Every process runs the same sweep
(as the jaxheli.sweep docstring asks) and writes the gathered result it receives.
"""

import os
import sys

os.environ["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"

import jax  # noqa: E402

# a process of its own (no conftest.py): float64 as the test that compares with it
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_cpu_collectives_implementation", "gloo")


def main() -> None:
    pid, port, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    jax.distributed.initialize(f"localhost:{port}", num_processes=2, process_id=pid)
    import numpy as np
    from _multihost_case import CASE

    import jaxheli

    assert jax.device_count() == 4 and jax.local_device_count() == 2
    r = jaxheli.sweep(CASE.fn, jaxheli.presets.load(CASE.preset), CASE.params, CASE.speeds)
    np.save(out, r.values["loads"])
    jax.distributed.shutdown()


if __name__ == "__main__":
    main()
