"""Checkpoints: the conserved state, time and counters of a run, written atomically.

``DIR/<name>.checkpoint.npz`` holds what a restart needs to continue and end
bit for bit where the uninterrupted run would: the state ``q`` at time ``t``
(a restart continues towards the same next output time, and every step
depends only on ``q``, ``t`` and that target), the number of snapshots
(and probe samples) already in ``DIR/<name>.nc``, the probe samples recorded
since the last snapshot, and the resolved case it belongs to.
"""
from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import numpy as np

from .atomic import replacing


@dataclasses.dataclass
class Checkpoint:
    q: np.ndarray
    t: float
    steps: int
    snapshots: int
    case: dict
    version: str
    probe_count: int = 0  # probe samples already in the result file
    probe_times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    probe_samples: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 0)))
    mass_added: float = 0.0  # by the vacuum treatment so far [kg per unit length/area in 1D/2D]
    ke_peak: float = 0.0  # peak kinetic energy so far (time.stop_kinetic_energy)
    settled_time: float = float("nan")  # when the kinetic energy fell below its threshold (nan: not yet)
    below_since: float = float("inf")  # since when it has been below (time.settle_window)


def path_for(directory, name) -> Path:
    return Path(directory) / f"{name}.checkpoint.npz"


def save(directory, name, ck: Checkpoint) -> Path:
    path = path_for(directory, name)
    buf = io.BytesIO()
    np.savez(
        buf,
        q=np.asarray(ck.q),
        t=np.float64(ck.t),
        steps=np.int64(ck.steps),
        snapshots=np.int64(ck.snapshots),
        case=np.frombuffer(json.dumps(ck.case, sort_keys=True).encode(), dtype=np.uint8),
        version=np.frombuffer(ck.version.encode(), dtype=np.uint8),
        probe_count=np.int64(ck.probe_count),
        probe_times=np.asarray(ck.probe_times),
        probe_samples=np.asarray(ck.probe_samples),
        mass_added=np.float64(ck.mass_added),
        ke_peak=np.float64(ck.ke_peak),
        settled_time=np.float64(ck.settled_time),
        below_since=np.float64(ck.below_since),
    )
    with replacing(path) as tmp:
        tmp.write_bytes(buf.getvalue())
    return path


def load(directory, name) -> Checkpoint:
    path = path_for(directory, name)
    with np.load(path) as z:
        return Checkpoint(
            q=z["q"],
            t=float(z["t"]),
            steps=int(z["steps"]),
            snapshots=int(z["snapshots"]),
            case=json.loads(bytes(z["case"]).decode()),
            version=bytes(z["version"]).decode(),
            probe_count=int(z["probe_count"]),
            probe_times=z["probe_times"],
            probe_samples=z["probe_samples"],
            mass_added=float(z["mass_added"]) if "mass_added" in z else 0.0,
            ke_peak=float(z["ke_peak"]) if "ke_peak" in z else 0.0,
            settled_time=float(z["settled_time"]) if "settled_time" in z else float("nan"),
            below_since=float(z["below_since"]) if "below_since" in z else float("inf"),
        )


def first_difference(a, b, prefix=""):
    """The first key (dotted) where two resolved cases differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{prefix}{k}"
            d = first_difference(a[k], b[k], f"{prefix}{k}.")
            if d:
                return d
        return None
    return None if a == b else prefix.rstrip(".")
