"""Command line: ``hertzflow run | cases | convergence | plot``.

Bad input (case file, ``--set``) prints one line naming the key, the value
and what is allowed, and exits with status 2 before any compute.  A run that
turns non-physical prints its diagnostic and exits with status 3.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is one ``--help`` away)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _parser():
    p = _Parser(prog="hertzflow", description="Continuum granular-media simulations on JAX")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a case file (or a shipped example by name)")
    r.add_argument("case")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    r.add_argument("--output", "-o", default="results", help="output directory (default: results)")
    r.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    r.add_argument("--no-figures", action="store_true")
    r.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                   help="multi-host run (jax.distributed): address of process 0")
    r.add_argument("--num-processes", type=int, default=1)
    r.add_argument("--process-id", type=int, default=0)
    r.add_argument("--restart", metavar="DIR", default=None,
                   help="continue the run whose output (and checkpoint) is in DIR; writes there")

    sub.add_parser("cases", help="list the shipped example cases")
    sub.add_parser("bench", help="throughput benchmarks (options: hertzflow bench --help)", add_help=False)

    c = sub.add_parser("convergence", help="grid-convergence study against the exact solution")
    c.add_argument("case")
    c.add_argument("--cells", type=int, nargs="+", default=[100, 200, 400, 800, 1600])
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    c.add_argument("--output", "-o", default="results")

    h = sub.add_parser("hyperbolicity", help="map where the flux Jacobian of the case's material turns complex")
    h.add_argument("case")
    h.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    h.add_argument("--alphas", type=float, nargs=3, default=None, metavar=("MIN", "MAX", "N"),
                   help="volume fractions sampled (default: alpha_c0 .. alpha_c0 + 0.15, 31)")
    h.add_argument("--shears", type=float, nargs=3, default=(0.0, 0.3, 61), metavar=("MIN", "MAX", "N"))
    h.add_argument("--output", "-o", default="results")

    pl = sub.add_parser("plot", help="redraw the figures of a result file")
    pl.add_argument("result")
    pl.add_argument("--output", "-o", default=None, help="directory (default: beside the result)")
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:  # its own options: hertzflow.bench
        from .bench import main as bench_main

        return bench_main(argv[1:])
    args = _parser().parse_args(argv)
    from .io.config import CaseError

    try:
        return _dispatch(args)
    except CaseError as err:
        print(f"hertzflow: error: {err}", file=sys.stderr)
        return 2


def _dispatch(args) -> int:
    from . import cases

    if args.command == "cases":
        for name, path in cases.shipped().items():
            print(f"{name:24s} {cases.describe(path)}")
        return 0
    if args.command == "plot":
        import xarray as xr

        from .io import figures

        path = Path(args.result)
        if not path.exists():
            print(f"hertzflow: error: {path}: no such result file", file=sys.stderr)
            return 2
        with xr.open_dataset(path) as ds:
            for f in figures.case_figures(ds.load(), Path(args.output) if args.output else path.parent):
                print(f)
        return 0
    if args.command == "hyperbolicity":
        import numpy as np

        from . import assemble
        from .analysis import hyperbolicity as H
        from .io.config import CaseError, load_case

        cfg, _ = load_case(cases.resolve(args.case), args.overrides)
        if cfg.material.model != "granular":
            raise CaseError(f"material.model = '{cfg.material.model}': the map samples shear, it needs 'granular'")
        mat = assemble.build_material(cfg)
        a0 = cfg.material.critical_volume_fraction
        lo, hi, n = args.alphas or (a0 + 0.002, a0 + 0.15, 31)
        alphas = np.linspace(lo, hi, int(n))
        shears = np.linspace(args.shears[0], args.shears[1], int(args.shears[2]))
        res = H.hyperbolicity_map(mat, alphas, shears, dim=max(cfg.dim, 2))
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        loss = res.first_loss()
        print(f"{'alpha':>8} {'first non-hyperbolic gamma_s':>30}")
        for a, g in zip(alphas[:: max(1, len(alphas) // 8)], loss[:: max(1, len(alphas) // 8)]):
            print(f"{a:8.4f} {('none sampled' if np.isnan(g) else f'{g:.4f}'):>30}")
        print(f"non-hyperbolic fraction of the sampled (alpha, gamma_s) plane: {np.mean(~res.hyperbolic):.3f}")
        print(H.figure_map(res, out / f"{cfg.name}_hyperbolicity.png", title=f"{cfg.name}: hyperbolicity"))
        return 0
    if args.command == "convergence":
        from .analysis import convergence

        res = convergence.study(cases.resolve(args.case), args.cells, args.overrides)
        print(convergence.format_table(res))
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        print(convergence.figure(res, out / f"{res['name']}_convergence.png"))
        return 0
    if args.command == "run":
        from .simulation import NonPhysicalError, Simulation
        from .studies import STUDIES, study_kind

        case = cases.resolve(args.case)
        if args.coordinator:
            from .parallel import initialize

            initialize(args.coordinator, args.num_processes, args.process_id)
        kind = study_kind(case)
        if kind is not None:
            return STUDIES[kind](case, args.overrides, Path(args.output), progress=not args.quiet)
        sim = Simulation.from_case(case, args.overrides)  # validates before any compute
        out = Path(args.restart) if args.restart else Path(args.output)
        try:
            ds = sim.run(output=out, progress=not args.quiet, figures=False if args.no_figures else None,
                         restart=args.restart is not None)
        except NonPhysicalError as err:
            print(f"hertzflow: run stopped: {err}", file=sys.stderr)
            return 3
        from .parallel import is_writer

        if not is_writer():
            return 0
        print(f"wrote {out / (sim.cfg.name + '.nc')}")
        if "non_hyperbolic" in ds:
            frac = ds.non_hyperbolic.mean([d for d in ds.non_hyperbolic.dims if d != "time"]).values
            print(f"cells outside the hyperbolic region: {frac[-1]:.2%} at the end, at most {frac.max():.2%} "
                  "(field non_hyperbolic in every snapshot)")
        from .analysis import repose

        for line in repose.summary(ds.attrs):
            print(line)
        errs = {k: v for k, v in ds.attrs.items() if k.startswith("l1_error_")}
        if errs:
            print("L1 error vs exact (relative to wave amplitude): " + ", ".join(f"{k[9:]} {v:.3e}" for k, v in errs.items()))
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
