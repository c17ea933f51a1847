"""The ``pulslam`` command.

Each command lives in its own module under :mod:`pulslam.commands` exposing
``register(app)``; this module only assembles them and turns library errors into one line
on stderr with exit status 2 (130 on Ctrl-C), never a traceback.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import typer
from typer.exceptions import Abort, Exit, TyperException

from pulslam.errors import PulslamError

# Command modules in the order their commands appear in ``pulslam --help``.
COMMAND_MODULES = (
    "worlds",
    "explore",
    "slam",
    "train",
    "evaluate",
    "plot",
    "sweep",
    "demo",
    "record",
    "config",
    "ros2",
)

app = typer.Typer(
    name="pulslam",
    help="SLAM-centric active exploration: simulator, SLAM, frontier/RRT and PUL-SLAM.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """SLAM-centric active exploration: simulator, SLAM, frontier/RRT and PUL-SLAM."""


def _register_commands() -> None:
    for name in COMMAND_MODULES:
        module_name = f"pulslam.commands.{name}"
        if importlib.util.find_spec(module_name) is None:
            continue
        importlib.import_module(module_name).register(app)


_register_commands()


def fail(message: str, code: int = 2) -> None:
    """Print ``pulslam: error: <message>`` (first line only) to stderr and exit."""
    first_line = str(message).strip().splitlines()[0] if str(message).strip() else "error"
    print(f"pulslam: error: {first_line}", file=sys.stderr)
    raise SystemExit(code)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script."""
    try:
        code = app(args=argv, standalone_mode=False)
        # Without standalone mode typer *returns* the exit code of a typer.Exit, and turns
        # Ctrl-C into a returned 130 instead of raising; commands themselves return None.
        if code == 130:
            raise KeyboardInterrupt
        if isinstance(code, int) and code != 0:
            raise SystemExit(code)
    except PulslamError as err:
        fail(str(err))
    except (Abort, KeyboardInterrupt):
        print("pulslam: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    except Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except TyperException as err:
        fail(err.format_message())
    except OSError as err:
        fail(f"{getattr(err, 'filename', '') or ''}: {err.strerror or err}".lstrip(": "))
    except MemoryError:  # a size no check caught: still one line, not a traceback
        fail("out of memory: an input asks for more memory than this machine has "
             "(check the sizes and resolutions it sets)")


if __name__ == "__main__":
    main()
