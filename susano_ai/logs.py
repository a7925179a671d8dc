"""Logging with structlog: readable console lines on a terminal, JSON lines otherwise.

Colours only when the stream is a terminal and ``NO_COLOR`` is not set (https://no-color.org);
the standard library's ``logging`` (asyncio's own messages, libraries) goes through the same
structlog output, so every line looks alike.
"""

from __future__ import annotations

import logging
import os
import sys
from typing import Literal

import structlog

_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING}


def use_colour(stream: object) -> bool:
    """Colours (and other escape codes) for ``stream``: a terminal, and ``NO_COLOR`` unset or
    empty."""
    if os.environ.get("NO_COLOR"):
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty is not None and isatty())


def configure_logging(
    level: str = "info",
    fmt: Literal["auto", "json", "console"] = "auto",
    stream: object = None,
) -> None:
    """Configure structlog once for this process (called by the command line entry points)."""
    out = stream if stream is not None else _Stderr()
    use_console = fmt == "console" or (fmt == "auto" and getattr(out, "isatty", lambda: False)())
    renderer: structlog.types.Processor = (
        structlog.dev.ConsoleRenderer(colors=use_colour(out))
        if use_console
        else structlog.processors.JSONRenderer()
    )
    threshold = _LEVELS.get(level, logging.ERROR)
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            structlog.processors.format_exc_info if not use_console else _identity,
            renderer,
        ],
        wrapper_class=structlog.make_filtering_bound_logger(threshold),
        logger_factory=structlog.PrintLoggerFactory(file=out),  # type: ignore[arg-type]
        cache_logger_on_first_use=False,
    )
    root = logging.getLogger()
    for handler in list(root.handlers):
        if isinstance(handler, _ToStructlog):
            root.removeHandler(handler)
    root.addHandler(_ToStructlog())
    root.setLevel(threshold)


class _Stderr:
    """Whatever ``sys.stderr`` is at the moment of writing (a test harness may swap it)."""

    def write(self, text: str) -> int:
        return sys.stderr.write(text)

    def flush(self) -> None:
        sys.stderr.flush()

    def isatty(self) -> bool:
        return sys.stderr.isatty()


class _ToStructlog(logging.Handler):
    """Hands each standard-library log record to structlog (same format, same stream)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            event = record.getMessage()
        except Exception:  # a bad format string in a library's message
            event = str(record.msg)
        extra = {"logger": record.name}
        if record.exc_info:
            extra["exception"] = logging.Formatter().formatException(record.exc_info)
        try:
            structlog.get_logger().log(record.levelno, event, **extra)
        except Exception:  # e.g. the stream was closed: logging's own way, never the caller's
            self.handleError(record)


def _identity(
    _logger: object, _name: str, event: structlog.types.EventDict
) -> structlog.types.EventDict:
    return event
