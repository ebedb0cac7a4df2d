"""Command lines built from typed dataclasses: each field is one documented flag."""

from __future__ import annotations

import dataclasses


def arg(default, help: str):
  """A dataclass field whose `help` becomes its command-line help text."""
  return dataclasses.field(default=default, metadata={"help": help})


def help_text(field: dataclasses.Field, shown_default) -> str:
  """A field's help with its default, escaped for argparse's % formatting."""
  return f"{field.metadata['help']} (default: {shown_default})".replace("%", "%%")
