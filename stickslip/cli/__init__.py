"""The ``stickslip`` command line: :func:`main` (the console entry point) and one module
per command (see :mod:`stickslip.cli.dispatch`)."""

from .dispatch import build_parser, main

__all__ = ["build_parser", "main"]
