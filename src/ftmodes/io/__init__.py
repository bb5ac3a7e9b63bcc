"""LIGGGHTS text outputs -> self-describing netCDF (parsers, writers, the per-run conversion)."""

from ftmodes.io.dumps import DumpFormatError, DumpFrame, read_dump, read_header, read_macro

__all__ = ["DumpFormatError", "DumpFrame", "read_dump", "read_header", "read_macro"]
