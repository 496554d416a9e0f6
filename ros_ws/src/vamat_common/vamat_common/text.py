"""Text from a request, made safe to log and to answer with: escaped, quoted and cut short.

A request's strings (object ids, episode ids, strategies) reach the logs and the answers. Left
as they are, a newline forges a console line of another node and a 10 MB id makes a 10 MB line.
"""

from __future__ import annotations

#: How many characters of a request string a log line or an answer shows.
SHOWN_CHARACTERS = 80


def shown(text: str, limit: int = SHOWN_CHARACTERS) -> str:
    """Return ``text`` quoted, control and non-ASCII characters escaped, cut after ``limit`` characters."""
    escaped = text.encode("unicode_escape").decode("ascii").replace("'", "\\'")
    if len(escaped) <= limit:
        return f"'{escaped}'"
    return f"'{escaped[:limit]}'... ({len(text)} characters)"
