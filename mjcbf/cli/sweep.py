"""``mjcbf sweep``: methods x agent counts x seeds, cached, with tables.

Everything a sweep needs is checked before the first run: the methods and
their optional dependencies, the executor, the output paths and every scene
of the grid. Without ``--methods`` every registered method runs, except
those whose optional dependency is missing (said in one line).
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
from pathlib import Path

from ..errors import MjcbfError
from .common import Command

REQUIREMENTS = {"orca": ("pyrvo", "peers")}
"""Method -> (module it imports, extra of mjcbf that installs it)."""


def _importable(module: str) -> bool:
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def _missing(method: str) -> tuple[str, str] | None:
    """``(module, extra)`` that ``method`` needs and cannot import here, or ``None``."""
    need = REQUIREMENTS.get(method)
    if need is None or _importable(need[0]):
        return None
    return need


def _int_list(text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}")


def configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("--methods", default=None,
                   help="comma-separated methods (default: every registered method whose "
                        "dependencies are installed)")
    p.add_argument("--agents", type=_int_list, default=[2, 4, 8, 12],
                   help="comma-separated agent counts (default 2,4,8,12)")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..SEEDS-1 (default 10)")
    p.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--scene", default="circle",
                   help="scene file, '{n}' replaced by the agent count "
                        "(e.g. scenes/circle{n}.toml), or a built-in formation (default circle)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="scene override for every run")
    p.add_argument("--tag", default=None, help="name of this parameter setting "
                                               "(default: 'default' or a hash of --set)")
    p.add_argument("--out", type=Path, default=Path("runs/sweep"),
                   help="cache directory of the runs (default runs/sweep)")
    p.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    p.add_argument("--executor", default="local",
                   help="'local' (process pool) or dask://HOST:PORT (extra 'cluster')")
    p.add_argument("--force", action="store_true", help="rerun cached runs")
    p.add_argument("--table", type=Path, default=None, help="write the markdown table here")
    p.add_argument("--csv", type=Path, default=None, help="write the CSV table here")
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing files at --table and --csv")
    p.add_argument("--quiet", action="store_true",
                   help="no progress report, no table on stdout")


def select_methods(text: str | None) -> list[str]:
    """The methods of ``--methods`` (checked), or the default list.

    Raises:
        MjcbfError: An unknown method, or a named one whose optional
            dependency is missing.
    """
    from ..controllers import method_names
    from ..experiments import ordered_methods

    if text is None:
        methods = []
        for m in ordered_methods(method_names()):
            need = _missing(m)
            if need is None:
                methods.append(m)
            else:
                print(f"mjcbf sweep: leaving out {m}: it needs {need[0]} "
                      f"(pip install 'mjcbf[{need[1]}]')", file=sys.stderr)
        return methods
    methods = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in methods if m not in method_names()]
    if unknown:
        raise MjcbfError(f"--methods: unknown {', '.join(unknown)} "
                         f"(valid: {', '.join(method_names())})")
    if not methods:
        raise MjcbfError("--methods: no method given")
    for m in methods:
        need = _missing(m)
        if need is not None:
            raise MjcbfError(f"--methods: '{m}' needs {need[0]}; install the extra: "
                             f"pip install 'mjcbf[{need[1]}]'")
    return methods


def _write(path: Path, flag: str, write) -> None:
    """Write ``path`` whole or not at all (:func:`mjcbf.rundir.write_file`)."""
    from ..rundir import write_file

    try:
        write_file(path, write)
    except OSError as exc:
        raise MjcbfError(f"{flag}: cannot write {path} ({exc.strerror or exc})") from None


def handle_sweep(args: argparse.Namespace) -> int:
    from ..experiments import (aggregate, check_executor, check_out_dir, check_output_path,
                               format_markdown, grid, open_executor, run_sweep, write_csv)

    methods = select_methods(args.methods)
    if not methods:
        raise MjcbfError("--methods: no method can run here")
    if args.seeds < 1 or args.first_seed < 0:
        raise MjcbfError("--seeds: must be >= 1 (and --first-seed >= 0)")
    if args.workers < 1:
        raise MjcbfError(f"--workers: must be >= 1, got {args.workers}")
    if not args.agents:
        raise MjcbfError("--agents: no agent count given")
    if any(n < 1 for n in args.agents):
        raise MjcbfError("--agents: every count must be >= 1")
    check_executor(args.executor)
    check_out_dir(args.out)
    for path, flag in ((args.table, "--table"), (args.csv, "--csv")):
        if path is not None:
            check_output_path(path, flag)
            if path.exists() and not args.overwrite:
                raise MjcbfError(f"{flag}: {path} exists; pass --overwrite to replace it")
    if args.table is not None and args.csv is not None \
            and args.table.resolve() == args.csv.resolve():
        raise MjcbfError(f"--csv: the same file as --table ({args.table})")
    if args.tag is not None:
        from ..rundir import safe_name

        if safe_name(args.tag) != args.tag:
            raise MjcbfError(f"--tag: must be one name of letters, digits, '.', '_', '+' "
                             f"and '-' (no '/', no leading '.'), got {args.tag!r}")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    specs = grid(methods, args.agents, seeds, scene=args.scene, overrides=args.overrides,
                 tag=args.tag)
    # Fail on a bad scene, agent count or override before starting workers.
    for spec in {(s.method, s.agents): s for s in specs}.values():
        spec.load()
    with open_executor(args.executor, args.workers) as ex:
        res = run_sweep(specs, args.out, executor=ex, force=args.force,
                        progress=not args.quiet)
    rows = aggregate(res.records)
    command = "mjcbf " + " ".join(shlex.quote(a) for a in sys.argv[1:]) \
        if sys.argv and sys.argv[0].endswith("mjcbf") else ""
    text = format_markdown(rows, command=command)
    if args.table:
        _write(args.table, "--table", lambda p: p.write_text(text))
    if args.csv:
        _write(args.csv, "--csv", lambda p: write_csv(rows, p))
    if not args.quiet:
        print(text)
        print(f"{res.simulated} runs simulated, {res.reused} reused from {args.out}, "
              f"{res.wall_s:.1f} s")
    return 0


COMMAND = Command(
    help="run a grid of methods, agent counts and seeds in parallel; write tables",
    description="Run every (method, agent count, seed) of a grid on a local process pool or "
                "a Dask cluster, reuse cached runs, and write the Table II-style summary.",
    configure=configure_sweep, handler=handle_sweep)
