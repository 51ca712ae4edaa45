"""Case overrides that several test modules run, kept in one place so that their runs compile one
program: the session's compilation cache (tests/conftest.py) then serves the later ones."""

#: the small 3D track (2 m x 0.4 m x 0.6 m, 5 cm cells, two 0.25 m x 0.4 m sleepers between walls 0.1 m
#: from their ends, loaded from t = 0) with three probes under the first sleeper at 0.125, 0.225 and
#: 0.325 m depth: tests/test_ballast.py's strip test, tests/test_examples.py's fingerprint and
#: tests/test_parallel.py's one-device run (each adds its own ``time.end``, which the loop traces)
TRACK_3D_PIECE = {
    "grid.upper": [2.0, 0.4, 0.6], "grid.cells": [40, 8, 12], "time.outputs": 1,
    "boundary.y_upper.number": 2, "boundary.y_upper.extent": [0.1, 0.5], "boundary.y_upper.start": 0.0,
    "output.probes": [{"name": f"s1_{k}", "position": [0.6, y, 0.3]} for k, y in (("a", 0.2875), ("b", 0.1875),
                                                                                   ("c", 0.0625))],
}
