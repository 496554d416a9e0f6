"""What vamat's command lines share: a bag they cannot use ends them in one line and exit code 2."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

from vamat_bag.reader import BagReadError

EXIT_BAD_INPUT = 2


@contextlib.contextmanager
def refusing_bad_bags(program: str) -> Iterator[None]:
    """Turn an unreadable bag, or one from others whose types are refused, into one line and exit 2."""
    try:
        yield
    except BagReadError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT) from None
