"""Command lines built from typed dataclasses: each field is one documented flag."""

from __future__ import annotations

import argparse
import dataclasses
import re

from mjsoccer import gl_backend


class Parser(argparse.ArgumentParser):
  """argparse's parser whose error is one line and a hint, not the whole usage.

  Once the command line is parsed (``--help`` has been answered), a command
  that renders (``renders``, the default) refuses, in the same one line, a
  MUJOCO_GL that names no rendering backend or one that cannot start here
  (`gl_backend.start_failure`), before any work; the real robot's and the
  replay's commands, which never import MuJoCo, pass ``renders=False``.
  """

  def __init__(self, *args, renders: bool = True, **kwargs):
    super().__init__(*args, **kwargs)
    self.renders = renders

  def parse_known_args(self, args=None, namespace=None):
    parsed = super().parse_known_args(args, namespace)
    if self.renders and gl_backend.start_failure() is not None:
      self.error(gl_backend.start_failure())
    return parsed

  def error(self, message: str):
    self.exit(2, f"{self.prog}: error: {message}\n{self.prog} --help lists the options.\n")


def arg(default, help: str):
  """A dataclass field whose `help` becomes its command-line help text."""
  return dataclasses.field(default=default, metadata={"help": help})


def to_json(config) -> dict:
  """A dataclass of plain fields as JSON values (tuples as lists)."""
  return {f.name: (list(v) if isinstance(v, tuple) else v)
          for f in dataclasses.fields(config) for v in [getattr(config, f.name)]}


def from_json(cls, values: dict):
  """``cls`` from `to_json`'s values (lists back to tuples); unknown fields are refused."""
  names = {f.name for f in dataclasses.fields(cls)}
  unknown = sorted(set(values) - names)
  if unknown:
    raise ValueError(f"unknown {cls.__name__} fields {unknown}; is the file from another "
                     "version of mjsoccer?")
  return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def help_text(field: dataclasses.Field, shown_default) -> str:
  """A field's help with its default (unless it states its own), escaped for
  argparse's % formatting."""
  text = field.metadata["help"]
  if "(default" not in text:
    text = f"{text} (default: {shown_default})"
  return text.replace("%", "%%")


def parse_scalar_args(cls, prog: str, description: str, argv=None):
  """``cls`` (a dataclass of int, float and str fields with `arg` help) from
  the command line: one ``--field-name`` flag per field, typed as its default."""
  parser = Parser(prog=prog, description=description,
                  formatter_class=argparse.RawDescriptionHelpFormatter)
  for field in dataclasses.fields(cls):
    parser.add_argument("--" + field.name.replace("_", "-"), dest=field.name,
                        type=type(field.default), default=field.default,
                        help=help_text(field, field.default))
  return cls(**vars(parser.parse_args(argv)))


def parse_preset_args(cls, presets: dict, parse_value, *, prog: str, description: str,
                      aliases: dict[str, list[str]] | None = None, argv=None):
  """``cls`` (a dataclass with a ``preset`` field and `arg` help on every
  field) from the command line: the preset's values, then each given
  ``--field-name`` parsed by ``parse_value(type, text, name)``. Bad values
  exit through argparse with a message naming the flag. With ``presets``
  None, ``cls`` has no preset: its defaults, then the given flags."""
  import typing
  parser = Parser(prog=prog, description=description)
  hints = typing.get_type_hints(cls)
  for field in dataclasses.fields(cls):
    default = field.default
    shown = ",".join(map(str, default)) if isinstance(default, tuple) else default
    flags = ["--" + field.name.replace("_", "-")] + (aliases or {}).get(field.name, [])
    parser.add_argument(*flags, dest=field.name, default=argparse.SUPPRESS,
                        metavar=field.name.upper(), help=help_text(field, shown))
  given = vars(parser.parse_args(argv))
  preset = given.pop("preset", "default")
  if presets is not None and preset not in presets:
    parser.error(f"unknown preset {preset!r}; choose one of: {', '.join(presets)}")
  values = dict(presets[preset]) if presets is not None else {}
  for name, text in given.items():
    try:
      values[name] = parse_value(hints[name], text, name)
    except ValueError as error:
      parser.error(f"--{name.replace('_', '-')} {text!r}: {_plain_words(str(error))}")
  try:
    return cls(preset=preset, **values) if presets is not None else cls(**values)
  except ValueError as error:
    parser.error(_as_flags(str(error), cls))


_PYTHON_WORDS = ((re.compile(r"invalid literal for int\(\) with base 10: ('.*')"),
                  r"\1 is not a whole number"),
                 (re.compile(r"could not convert string to float: ('.*')"), r"\1 is not a number"))


def _plain_words(message: str) -> str:
  """Python's conversion errors in a user's words."""
  for pattern, words in _PYTHON_WORDS:
    message = pattern.sub(words, message)
  return message


def _as_flags(message: str, cls) -> str:
  """A config's refusal (``field=value ...``) as the command line's words
  (``--field value ...``): the flag the user typed, a tuple as its comma list."""
  import ast
  for field in dataclasses.fields(cls):
    def flag(match, field=field):
      value = match.group(1)
      try:
        parsed = ast.literal_eval(value)
      except (ValueError, SyntaxError):
        parsed = value
      if isinstance(parsed, tuple):
        value = ",".join(map(str, parsed))
      elif isinstance(parsed, str):
        value = parsed
      return f"--{field.name.replace('_', '-')} {value}"
    message = re.sub(rf"\b{field.name}=(\([^)]*\)|'[^']*'|\S+?)(?=[:;, ]|$)", flag, message)
  return message


def run_resumable(prog: str, job, resume_note: str = "", out=None) -> int:
  """Runs ``job()`` for a command whose work resumes from its folder ``out``;
  its exit status: 0, 130 when interrupted (saying how to resume, and where),
  2 on bad input (ValueError, RuntimeError: the message names the problem and
  the fix)."""
  import sys
  try:
    job()
  except KeyboardInterrupt:
    where = f" in {out}" if out is not None else ""
    print(f"{prog}: interrupted; rerun the same command to resume{where} (or pass "
          f"--out {out if out is not None else '<the same folder>'}){resume_note}",
          file=sys.stderr)
    return 130
  except (ValueError, RuntimeError) as error:
    print(f"{prog}: error: {error}", file=sys.stderr)
    return 2
  return 0


def _number_list(text: str, kind, name: str) -> tuple:
  try:
    values = tuple(kind(part) for part in text.split(",") if part.strip())
  except ValueError:
    raise argparse.ArgumentTypeError(
        f"{text!r} is not a comma list of {name}s (e.g. 1,2,3)") from None
  if not values:
    raise argparse.ArgumentTypeError(f"{text!r} is empty; give a comma list of {name}s")
  return values


def int_list(text: str) -> tuple[int, ...]:
  """An argparse type: "10,30,60" -> (10, 30, 60)."""
  return _number_list(text, int, "integer")


def float_list(text: str) -> tuple[float, ...]:
  """An argparse type: "0.3,0.6" -> (0.3, 0.6)."""
  return _number_list(text, float, "number")


def choice_list(what: str, choices, *, allow_empty: bool = False):
  """An argparse type for a comma list of ``choices``: "sum,switch" ->
  ("sum", "switch"); an unknown name is refused with the choices."""
  choices = tuple(choices)

  def parse(text: str) -> tuple[str, ...]:
    names = tuple(part.strip() for part in text.split(",") if part.strip())
    if not names and not allow_empty:
      raise argparse.ArgumentTypeError(f"{text!r} is empty; give a comma list of: "
                                       f"{', '.join(choices)}")
    for name in names:
      if name not in choices:  # checks.check_choice's words (checks is this file's peer).
        raise argparse.ArgumentTypeError(f"unknown {what} {name!r}; choose one of: "
                                         f"{', '.join(choices)}")
    return names
  return parse


def text_list(text: str) -> tuple[str, ...]:
  """An argparse type: "runs/a,runs/b" -> ("runs/a", "runs/b"), for names the
  command checks itself (a run's methods, folders)."""
  parts = tuple(part.strip() for part in text.split(",") if part.strip())
  if not parts:
    raise argparse.ArgumentTypeError(f"{text!r} is empty; give a comma list")
  return parts
