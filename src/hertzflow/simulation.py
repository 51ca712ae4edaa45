"""Run a case: assemble once, advance with the jitted loop, write snapshots.

``run(case, overrides)`` is the Python entry point behind ``hertzflow run``.
"""
from __future__ import annotations

import dataclasses
import json
import time as _time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import tomli_w
import xarray as xr

from . import __version__
from . import assemble
from .io.config import CaseConfig, CaseError, load_case
from .numerics.loop import DT_COLLAPSE, NONPHYSICAL, SETTLED, advance
from .materials import thermo
from .parallel import is_writer, to_host
from .pytree import cast_floats


#: probe samples buffered on the device per call of the loop
PROBE_CAPACITY = 2048
#: steps per call of the loop in multi-host runs (checkpoints there: at snapshots only)
MULTIHOST_CHUNK = 256


class NonPhysicalError(RuntimeError):
    """The run left the admissible states; ``.diagnostic`` has the details."""

    def __init__(self, message, diagnostic):
        super().__init__(message)
        self.diagnostic = diagnostic


@dataclasses.dataclass
class Simulation:
    """Everything assembled for one case (objects are reused between runs)."""

    cfg: CaseConfig
    resolved: dict
    grid: object
    eq: object
    faces: tuple
    scheme: object
    dtype: object

    @classmethod
    def from_case(cls, case, overrides=None):
        cfg, resolved = load_case(case, overrides)
        from . import parallel

        grid = assemble.build_grid(cfg)
        devices, _ = parallel.plan(cfg, grid)  # device errors before any compute
        dtype = jnp.float32 if cfg.numerics.precision == "float32" else jnp.float64
        eq = cast_floats(assemble.build_equations(cfg), dtype)
        parallel.check_memory(grid, eq.nvar, jnp.dtype(dtype).itemsize, devices)  # before any array is made
        faces = cast_floats(assemble.build_faces(cfg), dtype)
        scheme = assemble.build_scheme(cfg, devices)
        return cls(cfg, resolved, grid, eq, faces, scheme, dtype)

    # -- state <-> output fields ----------------------------------------------
    def initial_state(self):
        w = assemble.initial_primitive(self.cfg, self.eq, self.grid)
        return self.place(self.eq.to_conserved(jnp.asarray(w, self.dtype)))

    def place(self, q):
        """Put a state on the device(s): sharded along one axis when the case runs on several."""
        from . import parallel

        n, axis = parallel.plan(self.cfg, self.grid)
        if n > 1:
            return parallel.place(np.asarray(q, dtype=self.dtype), n, axis, self.grid.dim)
        return jnp.asarray(q, self.dtype)

    def fields(self, q) -> dict:
        return cell_fields(self.eq, q)

    @property
    def field_names(self):
        return list(self.eq.output_names)

    def output_times(self):
        n = self.cfg.time.outputs
        return [self.cfg.time.end * i / n for i in range(n + 1)]

    # -- the run --------------------------------------------------------------
    def run(self, output=None, progress=False, figures=None, restart=False):
        """Run to ``time.end``; with ``restart``, continue from ``output``'s checkpoint.

        Returns the ``xarray.Dataset`` of all snapshots (read back from
        ``output/<name>.nc`` when writing to disk).
        """
        from .analysis import exact_for_case
        from .io import checkpoint as ck
        from .io.netcdf import SnapshotWriter

        cfg = self.cfg
        exact = exact_for_case.exact_solution(self) if cfg.output.exact else None
        names = self.field_names + ([f"{k}_exact" for k in ("density", "velocity", "pressure")] if exact else [])
        attrs = {
            "title": f"hertzflow: {cfg.name}",
            "case_name": cfg.name,
            "case": tomli_w.dumps(self.resolved),
            "hertzflow_version": __version__,
            "jax_backend": jax.default_backend(),
            "jax_devices": ", ".join(str(d) for d in jax.devices()),
            "devices_used": int(__import__("hertzflow.parallel", fromlist=["plan"]).plan(cfg, self.grid)[0]),
            "precision": cfg.numerics.precision,
            "source": "hertzflow " + __version__,
        }
        out_dir = Path(output) if output is not None and is_writer() else None
        if out_dir is not None:
            from .io.atomic import remove_stale

            remove_stale(out_dir, cfg.name)  # what a killed run may have left half-written
        path = out_dir / f"{cfg.name}.nc" if out_dir is not None else None
        checkpoints = out_dir is not None and cfg.output.checkpoints
        snapshots = []  # in memory when not writing to disk
        writer = vtk_series = None
        stats = dict(steps=0, wall=0.0, compile=0.0, mass_added=0.0, ke_peak=0.0, settled_time=np.nan,
                     below_since=np.inf)

        probe_idx, probe_meta = self.probe_cells()
        probe_names = self.field_names if probe_meta else ()
        pending = {"t": [], "q": []}  # probe samples since the last snapshot
        if restart:
            if output is None:
                raise CaseError("--restart needs the output directory of the interrupted run")
            c = self._load_checkpoint(Path(output))  # every process reads it; process 0 writes
            q = self.place(c.q)
            t, stats["steps"], done = c.t, c.steps, c.snapshots
            stats.update(mass_added=c.mass_added, ke_peak=c.ke_peak, settled_time=c.settled_time,
                         below_since=c.below_since)
            if len(c.probe_times):
                pending = {"t": [c.probe_times], "q": [c.probe_samples]}
            if out_dir is not None:
                writer = SnapshotWriter.resume(path, self.grid, names, done, probe_meta, probe_names, c.probe_count)
            if out_dir is not None and cfg.output.vtk:
                from .io.vtk import VTKSeries

                vtk_series = VTKSeries(out_dir, cfg.name, self.grid, resume_count=done)
        else:
            if out_dir is not None:
                writer = SnapshotWriter(path, self.grid, names, attrs, probes=probe_meta, probe_fields=probe_names)
                if cfg.output.vtk:
                    from .io.vtk import VTKSeries

                    vtk_series = VTKSeries(out_dir, cfg.name, self.grid)
                ck.path_for(out_dir, cfg.name).unlink(missing_ok=True)
            q, t, done = self.initial_state(), 0.0, 0

        def record(t, q):
            f = self.fields(q)
            if exact:
                f.update({f"{k}_exact": v for k, v in exact(t).items()})
            if writer:
                pt, pv = self._probe_fields(pending) if probe_meta else (None, None)
                writer.append(t, f, pt, pv)
                pending["t"], pending["q"] = [], []
                if vtk_series:
                    vtk_series.append(t, f)
            else:
                snapshots.append((t, f))

        multi = jax.process_count() > 1  # every process must take the same collective steps

        def save_checkpoint(t, q):
            if multi and output is not None and cfg.output.checkpoints:
                q = to_host(q)  # a collective: all processes gather, process 0 writes
            if checkpoints:
                pt = np.concatenate(pending["t"]) if pending["t"] else np.zeros(0)
                pq = np.concatenate(pending["q"]) if pending["q"] else np.zeros((0, self.eq.nvar, len(probe_meta or ())))
                ck.save(out_dir, cfg.name, ck.Checkpoint(to_host(q), t, stats["steps"], writer.count,
                                                           self.resolved, __version__, writer.probe_count, pt, pq,
                                                           stats["mass_added"], stats["ke_peak"], stats["settled_time"],
                                                           stats["below_since"]))
                stats["last_checkpoint"] = _time.perf_counter()

        if not restart:
            record(t, q)
            done = 1
            save_checkpoint(t, q)
        stats["last_checkpoint"] = _time.perf_counter()
        dt_min = cfg.time.dt_min or 1e-12 * cfg.time.end
        dx = tuple(jnp.asarray(v, self.dtype) for v in self.grid.dx)
        bar = _Progress(cfg.name, cfg.time.end, self.grid.size) if progress else None
        if bar:
            bar.update(t, stats)
        status_text = "completed"
        first = True
        settle = cfg.time.stop_kinetic_energy or None
        try:
            chunk = 8
            targets = list(self.output_times()[done:])
            if restart and not np.isnan(stats.get("settled_time", np.nan)):
                targets = [stats["settled_time"] + cfg.time.hold] if t < stats["settled_time"] + cfg.time.hold else []
            while targets:
                t_out = targets.pop(0)
                while t < t_out:
                    q_start, t_start = q, t  # kept for the replay (advance does not donate q)
                    w0 = _time.perf_counter()
                    watch = settle if np.isnan(stats["settled_time"]) else None
                    if probe_meta:
                        chunk = min(chunk, PROBE_CAPACITY)
                        out = advance(self.scheme, self.eq, self.faces, q, t, t_out, chunk, dx, dt_min, probe_idx,
                                      PROBE_CAPACITY, settle=watch, ke_peak=stats["ke_peak"],
                                      window=cfg.time.settle_window, below_since=stats["below_since"])
                    else:
                        out = advance(self.scheme, self.eq, self.faces, q, t, t_out, chunk, dx, dt_min,
                                      settle=watch, ke_peak=stats["ke_peak"],
                                      window=cfg.time.settle_window, below_since=stats["below_since"])
                    q, t_dev = out["q"], out["t"]
                    status = int(to_host(out["status"]))
                    n = int(to_host(out["steps"]))
                    stats["mass_added"] += float(to_host(out["mass_added"])) * self.grid.cell_volume
                    stats["ke_peak"] = float(to_host(out["ke_peak"]))
                    stats["below_since"] = float(to_host(out["below_since"]))
                    if probe_meta:
                        good = n if status in (0, 1, SETTLED) else n - 1  # not the sample of a failed step
                        pending["t"].append(to_host(out["times"])[:good])
                        pending["q"].append(to_host(out["samples"])[:good])
                    t = float(to_host(t_dev))
                    wall = _time.perf_counter() - w0
                    if first:
                        stats["compile"] = wall  # first call: compile + a few steps
                        first = False
                    else:
                        stats["wall"] += wall
                        stats["timed_steps"] = stats.get("timed_steps", 0) + n
                        # wall-clock adaptive, except across hosts (same chunks everywhere)
                        chunk = MULTIHOST_CHUNK if multi else int(np.clip(chunk * (0.3 / max(wall, 1e-3)), 1, 100000))
                    stats["steps"] += n
                    if bar:
                        bar.update(t, stats)
                    if status == NONPHYSICAL or status == DT_COLLAPSE:
                        q_good, t_good = self._replay(q_start, t_start, t_out, n - 1, dx, dt_min)
                        record(t_good, q_good)
                        diag = self._diagnose(q, t, q_good, t_good, status)
                        status_text = "stopped: " + diag["reason"]
                        if writer:
                            writer.set_attrs(status=status_text, stop_time=t, steps=stats["steps"], **self._accounting(stats))
                        raise NonPhysicalError(diag["message"], diag)
                    if status == SETTLED:
                        # kinetic energy below time.stop_kinetic_energy of its peak: the settled
                        # state is a snapshot; then only time.hold more seconds, one snapshot at the end
                        stats["settled_time"] = t
                        targets = [t + cfg.time.hold] if cfg.time.hold > 0 else []
                        break
                    if (not multi and t < t_out
                            and _time.perf_counter() - stats["last_checkpoint"] > cfg.output.checkpoint_interval):
                        save_checkpoint(t, q)
                record(t, q)
                save_checkpoint(t, q)
        finally:
            if bar:
                bar.close()
            if writer and status_text == "completed":
                rate = stats.get("timed_steps", 0) * self.grid.size / stats["wall"] if stats["wall"] > 0 else 0.0
                writer.set_attrs(status=status_text, steps=stats["steps"], cell_updates_per_second=rate,
                                 **self._accounting(stats))

        if writer:
            with xr.open_dataset(path) as f:
                ds = f.load()
        else:
            ds = _dataset(self, snapshots, attrs)
            ds.attrs.update(status=status_text, steps=stats["steps"], **self._accounting(stats))
        from .analysis import repose, track

        on_track = track.applies(cfg)  # a sleepers face: a loaded track, not a deposit (no angle of repose)
        deposit = repose.for_case(self, ds) if status_text == "completed" and not on_track else {}
        if deposit:
            ds.attrs.update(deposit)
            if writer:
                writer.set_attrs(**deposit)
        if status_text == "completed" and on_track:
            track.for_case(ds, path)  # arrival times, peaks, max_pressure (analysis.track)
        if exact:
            errs = {f"l1_error_{k}": v for k, v in exact_for_case.l1_errors(self, ds).items()}
            ds.attrs.update(errs)
            if writer:
                writer.set_attrs(**errs)
        if path is not None and (cfg.output.figures if figures is None else figures):
            from .io import figures as F

            F.case_figures(ds, out_dir)
        return ds

    def _accounting(self, stats):
        """Run totals written as attributes: the vacuum treatment's mass, the settling time."""
        out = {}
        if self.scheme.vacuum_on:
            total = float(np.sum(self._initial_mass()))
            out.update(vacuum_mass_added=stats["mass_added"], vacuum_mass_added_relative=stats["mass_added"] / total)
        if self.cfg.time.stop_kinetic_energy:
            out.update(kinetic_energy_peak=stats["ke_peak"] * self.grid.cell_volume,
                       settled=int(not np.isnan(stats["settled_time"])))
            if not np.isnan(stats["settled_time"]):
                out["settled_time"] = stats["settled_time"]
        return out

    def _initial_mass(self):
        if not hasattr(self, "_mass0"):
            self._mass0 = float(np.sum(to_host(self.initial_state()[0]))) * self.grid.cell_volume
        return self._mass0

    def probe_cells(self):
        """Flat indices and ``(name, cell centre)`` of the probes of the case."""
        probes = self.cfg.output.probes
        if not probes:
            return None, None
        idx, meta = [], []
        for p in probes:
            ijk = [int(np.clip(np.searchsorted(self.grid.edges(a), x, side="right") - 1, 0, self.grid.cells[a] - 1))
                   for a, x in enumerate(p.position)]
            idx.append(int(np.ravel_multi_index(ijk, self.grid.cells)))
            meta.append((p.name, [float(self.grid.centers(a)[i]) for a, i in enumerate(ijk)]))
        return jnp.asarray(idx, jnp.int32), meta

    def _probe_fields(self, pending):
        if not pending["t"]:
            return np.zeros(0), {n: np.zeros((0, 0)) for n in self.field_names}
        times = np.concatenate(pending["t"])
        samples = np.concatenate(pending["q"])  # (K, nvar, P)
        k, nv, p = samples.shape
        f = self.fields(jnp.asarray(np.transpose(samples, (1, 0, 2)).reshape(nv, k * p), self.dtype))
        return times, {n: f[n].reshape(k, p) for n in self.field_names}

    def _load_checkpoint(self, out_dir):
        from .io import checkpoint as ck

        p = ck.path_for(out_dir, self.cfg.name)
        if not p.exists():
            raise CaseError(f"--restart {out_dir}: no checkpoint {p.name} there (was the run started with --output {out_dir}?)")
        c = ck.load(out_dir, self.cfg.name)
        diff = ck.first_difference(json.loads(json.dumps(self.resolved)), c.case)
        if diff:
            raise CaseError(f"--restart {out_dir}: the checkpoint belongs to a different case (they differ at {diff})")
        if c.q.shape != (self.eq.nvar,) + tuple(self.grid.cells):
            raise CaseError(f"--restart {out_dir}: checkpoint state has shape {c.q.shape}, the case needs "
                            f"{(self.eq.nvar,) + tuple(self.grid.cells)}")
        return c

    def _replay(self, q_start, t_start, t_out, steps, dx, dt_min):
        if steps <= 0:
            return q_start, t_start
        out = advance(self.scheme, self.eq, self.faces, q_start, t_start, t_out, steps, dx, dt_min)
        return out["q"], float(to_host(out["t"]))

    def _diagnose(self, q_bad, t_bad, q_good, t_good, status):
        eq = self.eq
        qb = to_host(q_bad)
        bad = ~to_host(eq.admissible(q_bad)) | ~np.all(np.isfinite(qb), axis=0)
        cells = np.argwhere(bad)
        idx = tuple(cells[0]) if len(cells) else tuple(np.unravel_index(0, self.grid.cells))
        X = [self.grid.centers(a)[i] for a, i in enumerate(idx)]
        good = self.fields(q_good)
        names = eq.conserved_names
        state = {n: float(qb[(k,) + idx]) for k, n in enumerate(names)}
        before = {n: float(v[idx]) for n, v in good.items() if v.ndim == self.grid.dim}
        where = ", ".join(f"{a} = {x:.6g} m" for a, x in zip("xyz", X))
        reason = "non-physical state" if status == NONPHYSICAL else "time step collapsed below time.dt_min"
        broken = _violations(eq, qb[(slice(None),) + idx])
        if broken:
            reason += " (" + ", ".join(broken) + ")"
        hint = _likely_cause(self.cfg, idx, self.grid, broken)
        msg = (
            f"{reason} at t = {t_bad:.6g} s in cell {list(map(int, idx))} ({where}); "
            f"{len(cells)} bad cell(s); state: "
            + ", ".join(f"{k} = {v:.6g}" for k, v in state.items())
            + f"; last good state (t = {t_good:.6g} s) written as the final snapshot. Likely cause: {hint}"
        )
        return dict(reason=reason, message=msg, time=t_bad, cell=idx, position=X, state=state, before=before)


def _violations(eq, q_cell):
    """Which admissibility conditions one cell's conserved state breaks, in words."""
    q = jnp.asarray(q_cell)
    out = []
    if not np.all(np.isfinite(q_cell)):
        out.append("NaN or inf")
    rho = float(q[0])
    if rho <= 0:
        out.append(f"density {rho:.6g} <= 0")
    elif hasattr(eq.material, "critical_volume_fraction") and rho > float(eq.material.grain_density):
        out.append(f"volume fraction {rho / float(eq.material.grain_density):.6g} > 1")
    if eq.full and rho > 0:
        e = float(eq._internal_energy(q))
        ec = float(thermo.cold_energy(eq.material, q[0]))
        if e - ec < 0:
            out.append(f"thermal energy e - e_c = {e - ec:.6g} J/kg < 0")
    return out


def _likely_cause(cfg, idx, grid, broken=()):
    if any("volume fraction" in b for b in broken):
        return "a collision faster than the contact energy can stop (its pressure is bounded by (5/2) k rho_c)"
    near_face = [a for a, i in enumerate(idx) if i < 3 or i > grid.cells[a] - 4]
    if near_face:
        a = "xyz"[near_face[0]]
        side = "lower" if idx[near_face[0]] < 3 else "upper"
        return f"the boundary {a}_{side} = '{getattr(cfg.boundary, f'{a}_{side}').type}' (check its value)"
    if cfg.time.cfl > 0.9:
        return f"time.cfl = {cfg.time.cfl} is high (try 0.5)"
    if cfg.numerics.limiter != "minmod":
        return f"numerics.limiter = '{cfg.numerics.limiter}' (try 'minmod')"
    return "a strong wave near vacuum (try numerics.reconstruction = 'godunov' or a smaller time.cfl)"


#: cells per call of the compiled output fields (``eq.output_fields`` is cell by cell): one program per
#: equations and precision, whatever the grid or the number of probe samples.  Measured: the 3D granular
#: fields took 13 s to compile, once per grid shape before (docs/performance.md)
FIELD_BLOCK = 4096


@jax.jit
def _fields(eq, q):
    return eq.output_fields(q)


def cell_fields(eq, q) -> dict:
    """``eq.output_fields`` of a state ``(nvar, *cells)`` on this host, in blocks of ``FIELD_BLOCK`` cells
    (the last one padded with copies of the last cell)."""
    q = to_host(q)
    shape = q.shape[1:]
    n = int(np.prod(shape))
    flat = q.reshape(q.shape[0], n)
    blocks = max(1, -(-n // FIELD_BLOCK))
    if blocks * FIELD_BLOCK > n:
        flat = np.concatenate([flat, np.repeat(flat[:, -1:], blocks * FIELD_BLOCK - n, axis=1)], axis=1)
    parts = [_fields(eq, jnp.asarray(flat[:, b * FIELD_BLOCK:(b + 1) * FIELD_BLOCK])) for b in range(blocks)]
    return {k: np.concatenate([np.asarray(p[k]) for p in parts])[:n].reshape(shape) for k in parts[0]}


def _dataset(sim, snapshots, attrs):
    from .io.netcdf import FIELDS

    grid = sim.grid
    dims = tuple("xyz"[: grid.dim])
    coords = {"time": ("time", np.array([t for t, _ in snapshots]), {"units": "s"})}
    for a, d in enumerate(dims):
        coords[d] = (d, grid.centers(a), {"units": "m"})
    data = {}
    for name in snapshots[0][1]:
        units, long_name, _ = FIELDS.get(name, ("1", name, None))
        data[name] = (("time",) + dims, np.stack([f[name] for _, f in snapshots]), {"units": units, "long_name": long_name})
    return xr.Dataset(data, coords=coords, attrs=dict(attrs))


class _Progress:
    """A rich progress bar over simulated time, with ETA and cell-updates per second."""

    def __init__(self, name, end, cells):
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.cells = cells
        self.p = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("t = {task.completed:.4g} / {task.total:.4g} s"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[rate]}"),
            transient=False,
        )
        self.p.start()
        self.task = self.p.add_task(name, total=end, rate="compiling")

    def update(self, t, stats):
        steps = stats.get("timed_steps", 0)
        rate = f"{steps * self.cells / stats['wall'] / 1e6:.1f} M cell-updates/s" if stats["wall"] > 0 else "compiled"
        self.p.update(self.task, completed=t, rate=rate)

    def close(self):
        self.p.stop()


def run(case, overrides=None, output=None, progress=False, figures=None, restart=False) -> xr.Dataset:
    """Run a case (path, TOML dict or config) and return its ``xarray.Dataset``.

    ``overrides``: ``["section.key=value", ...]`` or ``{"section.key": value}``.
    ``output``: a directory for ``<name>.nc``, the checkpoint and figures (None: in memory only).
    ``restart``: continue from the checkpoint in ``output`` (bit for bit as if never stopped).
    """
    return Simulation.from_case(case, overrides).run(output=output, progress=progress, figures=figures, restart=restart)
