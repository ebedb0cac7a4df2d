"""One wording for a refused choice: the value given, and the ones there are."""

from __future__ import annotations

from collections.abc import Iterable


def check_choice(what: str, value, choices: Iterable, error: type[Exception] = ValueError):
  """``value`` if it is one of ``choices``; else ``error`` naming ``what``, the
  value and the choices: "unknown task 'kick'; choose one of: shoot, avoid"."""
  choices = tuple(choices)
  if value not in choices:
    raise error(f"unknown {what} {value!r}; choose one of: {', '.join(map(str, choices))}")
  return value
