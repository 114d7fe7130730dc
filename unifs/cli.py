"""Shared command-line plumbing: `EXPERIMENT [overrides...]`, and bad input exits 2 without a traceback."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Sequence

from unifs.errors import RunFailed, SpecError


TARGET_HELP = {
    "EXPERIMENT": "a spec file (experiments/*.yaml, or a bare name such as unifs) or a run directory (its config.yaml)",
    "RUN_DIR": "a run directory (runs/<training hash>/, holding the config.yaml its training saved)",
}


def spec_parser(prog: str, description: str, target: str = "EXPERIMENT", target_help: str = "") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog="overrides: a.b=value (YAML value), +a.b=value (add a key the spec does not set), "
        "group=choice (switch a defaults entry, e.g. schedule=ratio_32x); they apply left to right",
    )
    parser.add_argument(target.lower(), metavar=target, help=target_help or TARGET_HELP[target])
    parser.add_argument("overrides", nargs="*", help="key=value overrides")
    return parser  # parse with parser.parse_intermixed_args(argv): flags may follow overrides


def with_default_spec(argv: Sequence[str], default: str = "unifs") -> list[str]:
    """`task=lift ...` (an override first, no spec file) means experiments/<default>.yaml plus those overrides."""
    argv = list(argv)
    return [default, *argv] if argv and "=" in argv[0] and not Path(argv[0]).exists() else argv


INTERRUPTED = 130  # the exit status of a command stopped by Ctrl-C or SIGTERM (the shell's 128 + SIGINT)


def run_main(main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None) -> None:
    """Run a command: bad input (SpecError) exits 2, a failed run 1, Ctrl-C 130; never a traceback for these."""
    try:
        code = main(argv)
    except SpecError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except RunFailed as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(INTERRUPTED)
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        sys.stderr.close()
        sys.exit(0)
    sys.exit(code or 0)
