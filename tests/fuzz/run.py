"""Run the hostile-input corpus through ``inspect``, ``analyze`` and ``convert``.

``python -m tests.fuzz.run [--quick] [--timeout S] [--out DIR]`` builds the corpus
(``tests/fuzz/corpus.py``) from ``sample_logs/``, runs every case through the three
commands in fresh subprocesses, and prints one table of verdicts per command
(``make fuzz`` runs the full corpus; ``make test`` runs a quick subset in-process,
``tests/fuzz/test_corpus.py``). The verdicts:

- ``ok``: exit 0 (with a ``warning:`` line on the console where data was lost);
- ``silent``: exit 0 although data was lost and nothing said so on the console;
- ``clear``: exit 1 or 2 with exactly one ``error: <file>: ...`` line naming one of
  the case's files, no raw control characters, at most 4,100 characters;
- ``unclear``: a non-zero exit whose message breaks one of those rules;
- ``traceback``: an uncaught exception; ``hang``: no answer within the timeout.

Besides, every run is checked for the rules that hold whatever the verdict: no file
written outside the output path, no partial output after a failure, the inputs
unmodified, no raw control characters on the terminal.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tests.fuzz.corpus import Case, Sources, build_corpus, fresh_sources, snapshot

REPO = Path(__file__).resolve().parents[2]
COMMANDS = ("inspect", "analyze", "convert")
VERDICTS = ("ok", "silent", "clear", "unclear", "traceback", "hang")
MAX_LINE = 4100
CONTROL = {c for c in range(32) if c not in (9, 10)} | {127}


@dataclass
class Outcome:
    """One (case, command) run."""

    case: str
    kind: str
    command: str
    verdict: str
    exit_code: int | None
    seconds: float
    message: str = ""
    problems: list[str] = field(default_factory=list)
    """Violations of the always-rules (outside writes, partial output, ...)."""


def command_args(case: Case, command: str, out: Path) -> list[str]:
    """The argv (without the program name) one command gets for a case."""
    if command == "inspect":
        return ["inspect", str(case.log), *case.args]
    if command == "analyze":
        return [
            "analyze",
            str(case.log),
            "--learner",
            "nbc",
            "--out",
            str(out / "report"),
            *case.args,
        ]
    return ["convert", str(case.log), "-o", str(out / "trace.parquet"), *case.args]


def escaped(text: str) -> str:
    """How a name with control characters must appear in a message."""
    return "".join(
        c
        if ord(c) not in CONTROL and not 0x80 <= ord(c) < 0xA0
        else f"\\x{ord(c):02x}"
        if ord(c) != 10
        else "\\n"
        for c in text
    )


def judge(
    case: Case, exit_code: int | None, stderr: str, timed_out: bool, stdout: str = ""
) -> tuple[str, str]:
    """The verdict and the message line that decided it (``inspect`` lists warnings in its
    summary on stdout; the other commands print them on stderr)."""
    if timed_out:
        return "hang", ""
    if "Traceback (most recent call last)" in stderr or exit_code not in (0, 1, 2):
        tail = [line for line in stderr.splitlines() if line.strip()]
        return "traceback", tail[-1][:MAX_LINE] if tail else f"exit {exit_code}"
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    if exit_code == 0:
        said = (stderr + "\n" + stdout).splitlines()
        if case.expect_warning and not any(line.lstrip().startswith("warning") for line in said):
            return "silent", ""
        return "ok", ""
    if len(errors) != 1:
        return "unclear", (errors[0] if errors else stderr.strip()[:MAX_LINE])[:MAX_LINE]
    line = errors[0]
    names = {escaped(f.name) for f in case.files} | {escaped(case.log.name)}
    if (
        len(line) > MAX_LINE
        or any(ord(c) in CONTROL for c in line)
        or not any(n and n in line for n in names)
    ):
        return "unclear", line[:MAX_LINE]
    return "clear", line


def _outputs(work: Path) -> list[Path]:
    return sorted(p for p in work.rglob("*") if p.is_file())


def check_files(
    case: Case, command: str, work: Path, out: Path, exit_code: int | None, before: dict
) -> list[str]:
    """Violations of the rules that hold whatever the verdict."""
    problems = []
    written = _outputs(work)
    allowed = out.resolve()
    outside = [p for p in written if not p.resolve().is_relative_to(allowed)]
    if outside:
        problems.append(f"wrote outside the output: {[p.name for p in outside][:3]}")
    if exit_code not in (0, None) and [p for p in written if p.resolve().is_relative_to(allowed)]:
        problems.append("partial output after a failure")
    if snapshot(case.files) != before:
        problems.append("modified an input file")
    return problems


def run_subprocess(case: Case, command: str, timeout: float) -> Outcome:
    """Run one command in a fresh interpreter, in an empty working folder."""
    with tempfile.TemporaryDirectory(prefix="fuzz-") as tmp:
        work = Path(tmp)
        out = work / "out"
        out.mkdir()
        before = snapshot(case.files)
        argv = [
            sys.executable,
            "-c",
            "from ermtrace.cli.main import main; main()",
            *command_args(case, command, out),
        ]
        start = time.perf_counter()
        timed_out = False
        try:
            proc = subprocess.run(
                argv, cwd=work, capture_output=True, timeout=timeout, stdin=subprocess.DEVNULL
            )
            code: int | None = proc.returncode
            stderr = proc.stderr.decode("utf-8", "replace")
            stdout = proc.stdout.decode("utf-8", "replace")
            raw = proc.stderr + proc.stdout
        except subprocess.TimeoutExpired as exc:
            timed_out, code, stderr, stdout = True, None, "", ""
            raw = (exc.stderr or b"") + (exc.stdout or b"")
        seconds = time.perf_counter() - start
        verdict, message = judge(case, code, stderr, timed_out, stdout)
        problems = check_files(case, command, work, out, code, before)
        if any(b in CONTROL and b != 13 for b in raw.replace(b"\r\n", b"\n")):
            problems.append("raw control characters on the terminal")
        return Outcome(
            case.name, case.kind, command, verdict, code, round(seconds, 3), message, problems
        )


class Hang(BaseException):
    """Raised by ``bounded``'s alarm (a BaseException: no reader's ``except Exception`` eats it)."""


@contextlib.contextmanager
def bounded(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: object) -> None:
        raise Hang

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_inprocess(case: Case, command: str, timeout: float, work: Path) -> Outcome:
    """Run one command through ``ermtrace.cli.main.main`` in this interpreter."""
    import traceback

    from ermtrace.cli.main import main

    work.mkdir(parents=True)
    out = work / "out"
    out.mkdir()
    before = snapshot(case.files)
    err, std = io.StringIO(), io.StringIO()
    code: int | None = 0
    timed_out = False
    start = time.perf_counter()
    cwd = os.getcwd()
    os.chdir(work)
    try:
        with bounded(timeout), contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
            main(command_args(case, command, out))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except Hang:
        timed_out, code = True, None
    except Exception:
        err.write(traceback.format_exc())
        code = 1
    finally:
        os.chdir(cwd)
    seconds = time.perf_counter() - start
    stderr = err.getvalue()
    verdict, message = judge(case, code, stderr, timed_out, std.getvalue())
    problems = check_files(case, command, work, out, code, before)
    if any(ord(c) in CONTROL and c != "\r" for c in stderr + std.getvalue()):
        problems.append("raw control characters on the terminal")
    return Outcome(
        case.name, case.kind, command, verdict, code, round(seconds, 3), message, problems
    )


def table(outcomes: list[Outcome]) -> str:
    """Markdown: verdict counts per command, then the always-rule violations."""
    counts = {c: Counter(o.verdict for o in outcomes if o.command == c) for c in COMMANDS}
    lines = ["| result | " + " | ".join(COMMANDS) + " |", "|---|" + "---|" * len(COMMANDS)]
    for v in VERDICTS:
        lines.append(f"| {v} | " + " | ".join(str(counts[c][v]) for c in COMMANDS) + " |")
    bad = Counter(p.split(":")[0] for o in outcomes for p in o.problems)
    for p, n in sorted(bad.items()):
        lines.append(f"| {p} | {n} (all commands) | | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few cases per kind")
    parser.add_argument(
        "--timeout", type=float, default=60.0, help="seconds per run (a longer run is a hang)"
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="write results.json and table.md here"
    )
    parser.add_argument("--jobs", type=int, default=2, help="runs at once")
    parser.add_argument("--only", default=None, help="only cases whose name contains this")
    parser.add_argument(
        "--rerun",
        type=Path,
        default=None,
        help="only the (case, command) runs that failed in this earlier results.json",
    )
    parser.add_argument(
        "--inprocess",
        action="store_true",
        help="run every command in this interpreter (no start-up per run: about twice as "
        "fast; a hang is an alarm, a crash ends the whole run)",
    )
    parser.add_argument(
        "--every",
        type=int,
        default=1,
        metavar="K",
        help="only every K-th run of the list (a spread sample of every kind, for a short run)",
    )
    parser.add_argument(
        "--offset", type=int, default=0, help="with --every: start at this run (another sample)"
    )
    args = parser.parse_args(argv)
    from concurrent.futures import ThreadPoolExecutor

    with tempfile.TemporaryDirectory(prefix="fuzz-corpus-") as tmp:
        fresh = None if args.quick else fresh_sources(Path(tmp) / "fresh")
        cases = build_corpus(
            Path(tmp) / "corpus",
            Sources.from_folder(REPO / "sample_logs"),
            seed=0,
            quick=args.quick,
            fresh=fresh,
        )
        if args.only:
            cases = [c for c in cases if args.only in c.name]
        print(f"{len(cases)} cases x {len(COMMANDS)} commands", file=sys.stderr)
        jobs = [(c, cmd) for c in cases for cmd in c.commands]
        if args.rerun is not None:
            failed = {
                (o["case"], o["command"])
                for o in json.loads(args.rerun.read_text())
                if o["verdict"] not in ("ok", "clear") or o["problems"]
            }
            jobs = [(c, cmd) for c, cmd in jobs if (c.name, cmd) in failed]
        jobs = jobs[args.offset :: max(1, args.every)]
        progress = None
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            progress = (args.out / "progress.jsonl").open("w")

        def one(job: tuple[Case, str], k: int) -> Outcome:
            case, cmd = job
            if args.inprocess:
                o = run_inprocess(case, cmd, args.timeout, Path(tmp) / "work" / f"{k}")
            else:
                o = run_subprocess(case, cmd, args.timeout)
            if progress is not None:  # a long run can be watched (and survives a crash)
                progress.write(json.dumps(asdict(o)) + "\n")
                progress.flush()
            return o

        if args.inprocess:
            outcomes = [one(job, k) for k, job in enumerate(jobs)]
        else:
            with ThreadPoolExecutor(args.jobs) as pool:
                outcomes = list(pool.map(one, jobs, range(len(jobs))))
    text = table(outcomes)
    print(text)
    for o in outcomes:
        if o.verdict not in ("ok", "clear") or o.problems:
            print(f"  {o.command:8s} {o.verdict:9s} {o.case}: {o.message} {o.problems or ''}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.json").write_text(json.dumps([asdict(o) for o in outcomes], indent=1))
        (args.out / "table.md").write_text(text + "\n")
    failed = [o for o in outcomes if o.verdict not in ("ok", "clear") or o.problems]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
