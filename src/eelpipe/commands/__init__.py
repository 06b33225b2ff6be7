"""Subcommands of the ``eelpipe`` command line; each module has ``add_parser`` and ``run``.

Command modules may pass their (reStructuredText) module docstring as the parser's
``description``: :func:`eelpipe.cli.build_parser` turns every description into plain text with
:func:`plain_text` and formats it with :class:`HelpFormatter`.
"""

from __future__ import annotations

import argparse
import re

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")      # :mod:`eelpipe.x`, :class:`~a.B`
_LITERAL = re.compile(r"``([^`]+)``")             # ``code``
_INTERPRETED = re.compile(r"`([^`]+)`")           # `text`


def plain_text(text: str | None) -> str | None:
    """reStructuredText markup removed for ``--help``: ``x``, :role:`x` and `x` become x."""
    if text is None:
        return None
    text = _ROLE.sub(r"\1", text)
    text = _LITERAL.sub(r"\1", text)
    return _INTERPRETED.sub(r"\1", text)


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, but blank-line separated paragraphs of a description stay apart
    (argparse would join them into one)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        paragraphs = re.split(r"\n\s*\n", text.strip())
        return "\n\n".join(super(HelpFormatter, self)._fill_text(p, width, indent)
                           for p in paragraphs)
