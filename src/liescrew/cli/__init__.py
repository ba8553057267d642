"""``liescrew`` command line (also ``python -m liescrew``): one module per command (``validate``, ``info``,
``compile``, ``dynamics``, ``simulate``, ``dzhanibekov``, ``symbolic``, ``identify``, ``sweep``), the shared option
groups in :mod:`liescrew.cli.options`, the parser in :mod:`liescrew.cli.parser`, what is printed and how in
:mod:`liescrew.cli.output`. This module holds :func:`main`, the entry point; the CLI is the only place that prints."""

from __future__ import annotations

import sys

# the commands and helpers by their former names here (tests and scripts refer to them): re-exports
from liescrew.cli.compile import command as _compile  # noqa: F401
from liescrew.cli.dynamics import command as _dynamics  # noqa: F401
from liescrew.cli.dzhanibekov import command as _dzhanibekov  # noqa: F401
from liescrew.cli.identify import command as _identify  # noqa: F401
from liescrew.cli.info import command as _info  # noqa: F401
from liescrew.cli.options import BASE_NAMES, MAX_STEPS, URDF_HELP, UsageError
from liescrew.cli.options import run as _call
from liescrew.cli.options import urdf_path as _urdf_path  # noqa: F401
from liescrew.cli.output import show_notices as _show_notices
from liescrew.cli.output import table as _table  # noqa: F401
from liescrew.cli.output import to_json as _json  # noqa: F401
from liescrew.cli.parser import build_parser
from liescrew.cli.parser import negative_values as _negative_values
from liescrew.cli.simulate import command as _simulate  # noqa: F401
from liescrew.cli.sweep import command as _sweep  # noqa: F401
from liescrew.cli.symbolic import command as _symbolic  # noqa: F401
from liescrew.cli.validate import command as _validate  # noqa: F401
from liescrew.errors import URDFError, URDFWarning

__all__ = ["main", "build_parser", "BASE_NAMES", "MAX_STEPS", "URDF_HELP", "UsageError"]


def main(argv: list[str] | None = None) -> int:
    """The ``liescrew`` command. Exit status: 0 done, 1 a check failed (or an internal error, in one line), 3
    ``validate`` could not run a comparison (ERROR: memory, the cache, …, not a verdict on the dynamics), 2 a
    user error (one line naming the argument or the file). Never a traceback (``LIESCREW_DEBUG=1`` shows it)."""
    import os

    parser = build_parser()
    args = parser.parse_args(_negative_values(list(sys.argv[1:] if argv is None else argv)))
    _show_notices()
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    import numpy as np

    try:
        return _call(args)
    except UsageError as e:
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except URDFWarning as e:  # --strict: the URDF's warning is an error
        print(f"liescrew {args.command}: {e} (--strict)", file=sys.stderr)
        return 2
    except (FileNotFoundError, URDFError, ValueError, TypeError, np.linalg.LinAlgError) as e:
        if os.environ.get("LIESCREW_DEBUG"):
            raise
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `liescrew info robot.urdf | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"\nliescrew {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:  # never a verdict, never "internal error": the arguments asked for too much
        print(
            f"liescrew {args.command}: out of memory: the arguments ask for more memory than this machine has "
            "(use fewer samples, states or steps)",
            file=sys.stderr,
        )
        return 2
    except OSError as e:  # a file that could not be written after all
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # a bug: one line that says so, never a traceback
        if os.environ.get("LIESCREW_DEBUG"):
            raise
        print(
            f"liescrew {args.command}: internal error ({type(e).__name__}: {e}); please report it "
            "(LIESCREW_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
