"""The ``triplex`` command line.

``triplex run FILE`` runs a fault-injection campaign (``scenarios/*.yaml``), ``triplex validate
FILE`` checks one, ``triplex schema`` prints the campaign file's JSON Schema, ``triplex replay
DIR RUN_ID`` reruns one run of a campaign alone; ``triplex demo`` runs the built-in default
scenario, ``triplex paper --out DIR`` regenerates the paper's figures and numbers, ``triplex
bench`` the benchmarks. Errors in what the user gave are printed as one line naming what was
wrong, with exit status 2; never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from triplex.errors import FaultError, TriplexError
from triplex.system.engines import ENGINES

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="triplex",
        description="Triplex fault-tolerant redundancy management (voting, mid-value select, "
        "Kalman + GLR fault detection) for the active vibration isolation system.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="run a fault-injection campaign (YAML)")
    run.add_argument("file", type=Path, help="the campaign file (scenarios/*.yaml)")
    run.add_argument("--out", type=Path, default=None, help="results folder (triplex-out/NAME)")
    run.add_argument(
        "--workers", type=_positive, default=None, help="local processes (default: all cores)"
    )
    run.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler, tcp://HOST:PORT"
    )
    run.add_argument("--batch-size", type=_positive, default=None, help="runs per batch")
    run.add_argument("--no-report", action="store_true", help="no report.html and figures")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    val = sub.add_parser("validate", help="check campaign files without running them")
    val.add_argument("files", type=Path, nargs="+")
    sch = sub.add_parser("schema", help="print the campaign file's JSON Schema")
    sch.add_argument("--out", type=Path, default=None, help="write it to this file")
    rep = sub.add_parser("replay", help="rerun one run of a campaign alone")
    rep.add_argument("dir", type=Path, help="the campaign's results folder")
    rep.add_argument("run_id", type=_nonnegative, help="the run's run_id")
    rep.add_argument("--traces", action="store_true", help="save its time traces and a plot")
    rep.add_argument("--out", type=Path, default=None, help="where (default DIR/replay)")
    demo = sub.add_parser("demo", help="inject a fault in each plane and show what was caught")
    demo.add_argument("--out", type=Path, default=Path("triplex-out"), help="output folder")
    demo.add_argument("--seed", type=int, default=2026, help="seed of the run")
    demo.add_argument(
        "--engine",
        choices=ENGINES,
        default="batched",
        help="batched: the three channels in this process (default); processes: one OS "
        "process per channel, exchanging framed 12-bit words",
    )
    cl = sub.add_parser("claims", help="search every claim for counterexamples; print the table")
    cl.add_argument(
        "--examples", type=_positive, default=None, help="examples per claim (default 48)"
    )
    cl.add_argument("--seed", type=_nonnegative, default=0, help="root seed of the search")
    cl.add_argument("--out", type=Path, default=Path("triplex-out/claims"), help="output folder")
    cl.add_argument("--thorough", action="store_true", help="256 examples per claim")
    cl.add_argument("--only", action="append", default=[], metavar="CLAIM", help="this claim")
    cl.add_argument("--quiet", action="store_true", help="no progress bar")
    paper = sub.add_parser("paper", help="regenerate the paper's figures 5-12 and paper.json")
    paper.add_argument("--out", type=Path, default=Path("triplex-out"), help="output folder")
    bench = sub.add_parser(
        "bench", add_help=False, help="run the benchmark suite (python -m benchmarks --help)"
    )
    bench.add_argument("args", nargs=argparse.REMAINDER)  # (handled before parsing)
    return p


def _whole(lo: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``lo``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or v < lo:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {lo}, got {text!r}")
        return v

    return parse


_positive = _whole(1)
_nonnegative = _whole(0)


def _bench(argv: Sequence[str]) -> int:
    """``triplex bench ARGS``: the benchmark suite installed with triplex."""
    import importlib

    for name in ("triplex_benchmarks.__main__", "benchmarks.__main__"):
        try:
            suite = importlib.import_module(name)
        except ModuleNotFoundError:
            continue
        return int(suite.main(list(argv)))
    print("triplex: error: the benchmark suite is not installed", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``triplex`` console script."""
    raw = list(sys.argv[1:] if argv is None else argv)
    if raw[:1] == ["bench"]:  # every later argument is the suite's own
        return _bench(raw[1:])
    args = _parser().parse_args(raw)
    try:
        if args.command in ("run", "validate", "schema", "replay"):
            import triplex.apps.campaigns as campaigns

            if args.command == "run":
                return campaigns.run(
                    args.file,
                    args.out,
                    workers=args.workers,
                    scheduler=args.scheduler,
                    batch_size=args.batch_size,
                    report=not args.no_report,
                    quiet=args.quiet,
                )
            if args.command == "validate":
                return campaigns.validate(args.files)
            if args.command == "schema":
                return campaigns.schema(args.out)
            return campaigns.replay(args.dir, args.run_id, traces=args.traces, out=args.out)
        if args.command == "claims":
            from triplex.apps.claims import run_claims

            return run_claims(
                args.examples,
                args.seed,
                args.out,
                thorough=args.thorough,
                only=args.only,
                quiet=args.quiet,
            )
        if args.command == "demo":
            from triplex.apps.demo import run_demo

            print(run_demo(out_dir=args.out, seed=args.seed, engine=args.engine))
        elif args.command == "paper":
            from triplex.apps.paper import write_paper

            result = write_paper(args.out)
            print(f"wrote {args.out / 'paper.json'} and {len(result.get('figures', []))} figures")
    except (TriplexError, FaultError) as e:
        print(f"triplex: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `triplex replay DIR 3 | head`: the reader has gone
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        print(f"triplex: error: {e.filename or ''}: {e.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        print(f"triplex: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except Exception as e:
        if type(e).__name__ != "ArrowCancelled":  # pyarrow's form of a Ctrl-C in its I/O
            raise
        print("triplex: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
