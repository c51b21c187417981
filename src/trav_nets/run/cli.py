"""What the entry points share: user errors as one line on stderr, exit status 2."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

from trav_nets.export import PredictorFormatError
from trav_nets.run.families import IncompatibleConfigError
from trav_nets.run.loading import RunLoadError

#: errors that mean "the input is wrong", raised by trav_nets with a message naming it
USER_ERRORS = (
    FileNotFoundError,
    FileExistsError,
    NotADirectoryError,
    IncompatibleConfigError,
    PredictorFormatError,
    RunLoadError,
    ValueError,
    KeyError,
)


@contextlib.contextmanager
def report_errors(prog: str) -> Iterator[None]:
    """Turn a user error into ``<prog>: <message>`` on stderr and exit status 2.

    ``TRAV_NETS_TRACEBACK=1`` keeps the traceback (for debugging trav_nets itself).
    """
    try:
        yield
    except USER_ERRORS as e:
        if os.environ.get("TRAV_NETS_TRACEBACK"):
            raise
        message = e.args[0] if isinstance(e, KeyError) and e.args else e
        print(f"{prog}: {message}", file=sys.stderr)
        print(f"{prog}: (TRAV_NETS_TRACEBACK=1 shows where it was raised)", file=sys.stderr)
        raise SystemExit(2) from None
