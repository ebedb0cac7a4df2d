"""Every command line the docs show is accepted as written by its command's parser.

The commands are read from the ```bash blocks of README.md, docs/usage.md and
docs/realrobot.md and from their inline code with options (continued lines
joined, comments dropped, ``<name>`` placeholders filled, optional ``[...]``
parts left out). Running each would
take from seconds to half an hour, so each is parsed, flags and values
checked, and stopped there; the cheap ones that run for real have their own
tests (the sweep's tiny preset, the comparison recipe, the emulator).
"""

import importlib
import pathlib
import re
import shlex

import pytest

from mjsoccer import cli

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs/usage.md", "docs/realrobot.md")
# How each command parses (a function of argv), or None: its main(argv), stopped
# once its cli.Parser has parsed the line.
PARSERS = {"mjsoccer.train": ("mjsoccer.training.config", "parse_args"),
           "mjsoccer.sweep": ("mjsoccer.sweep.config", "parse_args"),
           "mjsoccer.deeprl": ("mjsoccer.deeprl.__main__", "parse_args"),
           "mjsoccer.bench": ("mjsoccer.bench.speed", "main")}


def documented_commands() -> list[tuple[str, str, list[str]]]:
  """(where, module, argv) of every ``python -m mjsoccer...`` line shown."""
  found = []
  for doc in DOCS:
    text = (ROOT / doc).read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    lines = [line.split(" #")[0] for block in blocks
             for line in block.replace("\\\n", " ").splitlines()]
    prose = re.sub(r"```.*?```", "", text, flags=re.S)  # Inline: a bare name names a command.
    lines += [span for span in re.findall(r"`(python -m mjsoccer[^`]*)`", prose)
              if len(span.split()) > 3]
    commands = [part.strip() for line in lines for part in line.split("&&")]
    for command in commands:
      if not command.startswith("python -m mjsoccer") or "..." in command:
        continue
      command = re.sub(r"\[[^\]]*\]", "", command).replace("<name>", "documented")
      words = shlex.split(command)
      found.append((doc, words[2], words[3:]))
  return found


class _Parsed(Exception):
  """The command's parser accepted its line: stop before any work."""


@pytest.mark.parametrize("doc, module, argv", documented_commands(),
                         ids=lambda value: value if isinstance(value, str) else " ".join(value))
def test_a_documented_command_line_parses_as_written(monkeypatch, doc, module, argv):
  errors = []
  original = cli.Parser.error

  def error(self, message):
    errors.append(message)
    original(self, message)

  def parsed(self, args=None, namespace=None):
    result = original_parse(self, args, namespace)
    if stop_at_parse:
      raise _Parsed
    return result

  original_parse = cli.Parser.parse_known_args
  monkeypatch.setattr(cli.Parser, "error", error)
  monkeypatch.setattr(cli.Parser, "parse_known_args", parsed)
  home, function = PARSERS.get(module, (module, "main"))
  stop_at_parse = function == "main"
  try:
    getattr(importlib.import_module(home), function)(argv)
  except _Parsed:
    pass
  except SystemExit as exit_:
    pytest.fail(f"{doc}: python -m {module} {' '.join(argv)} was refused: {errors or exit_}")
  assert not errors


def test_the_docs_show_the_commands_this_test_reads():
  modules = {module for _, module, _ in documented_commands()}
  assert {"mjsoccer.train", "mjsoccer.sweep", "mjsoccer.replay", "mjsoccer.realrobot.run",
          "mjsoccer.realrobot.calibrate", "mjsoccer.hil.emulator"} <= modules
