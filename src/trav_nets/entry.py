"""What the entry points share: a user error is one line on stderr and exit status 2.

trav_nets raises built-in exception types (or subclasses of them) whose message names the
argument, file or key and what was expected; the entry points (``train.py``,
``evaluate.py``, ``export.py``, ``simulate.py``) print that message instead of a
traceback. ``TRAV_NETS_TRACEBACK=1`` keeps the traceback, for debugging trav_nets itself.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

#: errors that mean "the input is wrong" (trav_nets' own error classes subclass these)
USER_ERRORS = (FileNotFoundError, FileExistsError, NotADirectoryError, ValueError, KeyError)


@contextlib.contextmanager
def report_errors(prog: str) -> Iterator[None]:
    """Turn a user error raised inside into ``<prog>: <message>`` on stderr and exit 2."""
    try:
        yield
    except USER_ERRORS as e:
        if os.environ.get("TRAV_NETS_TRACEBACK"):
            raise
        message = e.args[0] if isinstance(e, KeyError) and e.args else e
        print(f"{prog}: {message}", file=sys.stderr)
        raise SystemExit(2) from None
