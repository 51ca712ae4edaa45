"""Benchmarks: ``python benchmarks/run.py [--devices N] ...`` = ``hertzflow bench ...``.

``--devices N`` on a CPU splits the host into N XLA devices (set before JAX starts).
See ``hertzflow bench --help`` and docs/performance.md.
"""
import os
import sys

if "--devices" in sys.argv:
    n = sys.argv[sys.argv.index("--devices") + 1]
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n}".strip()

from hertzflow.bench import main  # noqa: E402

sys.exit(main())
