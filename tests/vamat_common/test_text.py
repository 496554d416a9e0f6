"""Request strings in logs and answers: escaped so they cannot forge a line, cut so they stay short."""

from __future__ import annotations

from vamat_common.text import SHOWN_CHARACTERS, shown


def test_control_characters_are_escaped_and_quoted() -> None:
    assert shown("study63_000") == "'study63_000'"
    assert shown("x\n[camera] INJECTED") == "'x\\n[camera] INJECTED'"
    assert "\n" not in shown("a\nb\r\x1b[31mred") and "\x1b" not in shown("\x1b[31m")
    assert shown("it's") == "'it\\'s'"


def test_long_strings_are_cut_and_say_how_long_they_were() -> None:
    text = shown("a" * 10_000_000)
    assert len(text) < SHOWN_CHARACTERS + 40 and text.endswith("(10000000 characters)")
