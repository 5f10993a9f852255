"""``mars bench NAME``: run a benchmark (or ``all``) and print, and optionally save, its table."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import bench
from bench.report import ReportError, render_report, render_table, update_report, validate_result
from mars.cli import CliError, OneLineParser
from mars.files import read_text

ORDER = ("core", "planner", "sim", "upload", "api")


def available() -> list[str]:
    names = [m.name for m in pkgutil.iter_modules(bench.__path__) if m.name not in ("report",) and not m.name.startswith("_")]
    return sorted(names, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))


def _module(name: str) -> ModuleType:
    return importlib.import_module(f"bench.{name}")


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    names = available()
    parser = subparsers.add_parser(
        "bench", help="run benchmarks (" + ", ".join(names) + ", or all)",
        description="Run a benchmark and print its table. Every figure is beside a baseline or peer measured in "
                    "the same run; `mars bench all --report docs/benchmarks.md` writes the benchmark report. "
                    "`mars bench NAME --help` shows a benchmark's own options.",
    )
    parser.add_argument("bench_name", metavar="NAME", choices=[*names, "all"], help=" | ".join([*names, "all"]))
    parser.add_argument("bench_args", nargs=argparse.REMAINDER, help="options of that benchmark")
    parser.set_defaults(func=run)


def _parser_for(name: str) -> argparse.ArgumentParser:
    parser = OneLineParser(prog=f"mars bench {name}")
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the result as JSON")
    parser.add_argument("--quick", action="store_true", help="a short run (seconds) for smoke tests")
    if name == "all":
        parser.add_argument("--report", type=Path, metavar="PATH", help="write the markdown report")
    else:
        parser.add_argument("--report", type=Path, metavar="PATH",
                            help="update this benchmark's rows and note in a report `mars bench all --report` wrote "
                                 "(the others are kept; a line says when this one was re-measured)")
        module = _module(name)
        parser.description = (module.__doc__ or name).strip()
        module.add_arguments(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    sub_args = _parser_for(args.bench_name).parse_args(args.bench_args)
    if sub_args.json is not None:  # checked before the run: a bad path must not throw minutes of work away
        folder = sub_args.json.parent
        if not folder.is_dir() or not os.access(folder, os.W_OK):
            raise CliError(f"--json: cannot write {sub_args.json}: {folder} is not a writable directory")
    if args.bench_name != "all" and sub_args.report is not None:  # checked before the run, like --json
        _read_report(sub_args.report)
    if args.bench_name == "all":
        return run_all(sub_args)
    return run_single(args.bench_name, sub_args, command=_recorded_command(args.bench_name, args.bench_args))


def _recorded_command(name: str, bench_args: list[str]) -> str:
    """The command line the report names as what measured it: without ``--json`` (where a copy went, not what was
    measured) and with an absolute ``--report`` path cut to the file's name (no machine's paths in the report)."""
    words = ["mars bench", name]
    rest = iter(bench_args)
    for word in rest:
        flag, eq, value = word.partition("=")
        if flag == "--json":
            if not eq:
                next(rest, None)
            continue
        if flag == "--report":
            value = value if eq else next(rest, "")
            words.append(f"--report {Path(value).name if Path(value).is_absolute() else value}")
            continue
        words.append(word)
    return " ".join(words)


def _run_one(name: str, args: argparse.Namespace) -> dict[str, Any]:
    t0 = time.perf_counter()
    print(f"bench {name}: running...", file=sys.stderr, flush=True)
    result: dict[str, Any] = _module(name).run(args)
    validate_result(result)
    print(f"bench {name}: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return result


def _read_report(path: Path) -> str:
    text = read_text(path, CliError, "--report: ")
    try:
        update_report(text, {"name": "-", "rows": []}, command="-")
    except ReportError as exc:
        raise CliError(f"--report: {path}: {exc}") from None
    return text


def run_single(name: str, args: argparse.Namespace, *, command: str = "") -> int:
    result = _run_one(name, args)
    print(render_table([result]))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    if args.report:
        text = update_report(_read_report(args.report), result, command=command or f"mars bench {name}")
        args.report.write_text(text, encoding="utf-8")
        print(f"updated {args.report}", file=sys.stderr)
    return 0


def run_all(args: argparse.Namespace) -> int:
    results: list[dict[str, Any]] = []
    failures: list[str] = []
    for name in available():
        try:
            sub_args = _parser_for(name).parse_args(["--quick"] if args.quick else [])
            results.append(_run_one(name, sub_args))
        except Exception as exc:  # noqa: BLE001 -- one benchmark failing must not hide the others (each is reported)
            failures.append(f"{name}: {type(exc).__name__}: {exc}")
            print(f"bench {name}: FAILED: {exc}", file=sys.stderr)
    print(render_table(results))
    command = "make bench" if not args.quick else "mars bench all --quick --report ..."
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(render_report(results, command=command, failures=failures), encoding="utf-8")
        print(f"wrote {args.report}", file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps({"results": results, "failures": failures}, indent=2) + "\n", encoding="utf-8")
    if failures and not results:
        raise CliError("every benchmark failed")
    return 1 if failures else 0
