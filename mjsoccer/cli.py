"""Command lines built from typed dataclasses: each field is one documented flag."""

from __future__ import annotations

import dataclasses


def arg(default, help: str):
  """A dataclass field whose `help` becomes its command-line help text."""
  return dataclasses.field(default=default, metadata={"help": help})


def help_text(field: dataclasses.Field, shown_default) -> str:
  """A field's help with its default, escaped for argparse's % formatting."""
  return f"{field.metadata['help']} (default: {shown_default})".replace("%", "%%")


def parse_scalar_args(cls, prog: str, description: str, argv=None):
  """``cls`` (a dataclass of int, float and str fields with `arg` help) from
  the command line: one ``--field-name`` flag per field, typed as its default."""
  import argparse
  parser = argparse.ArgumentParser(prog=prog, description=description,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  for field in dataclasses.fields(cls):
    parser.add_argument("--" + field.name.replace("_", "-"), dest=field.name,
                        type=type(field.default), default=field.default,
                        help=help_text(field, field.default))
  return cls(**vars(parser.parse_args(argv)))
