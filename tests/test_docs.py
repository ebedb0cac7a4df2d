"""The front door: the README's two commands, and docs whose links resolve."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s]+)\)")
HISTORY = re.compile(r"\b(this|last|next|previous|earlier) session|\bthe issue\b|\bissue's\b",
                     re.IGNORECASE)


def _docs():
  return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_the_readme_opens_with_its_two_commands_and_ci_runs_the_second():
  text = (ROOT / "README.md").read_text()
  assert len(text.splitlines()) <= 150
  block = text.split("```bash\n", 1)[1].split("```", 1)[0]
  commands = [line.split("  #")[0].strip() for line in block.strip().splitlines()]
  assert len(commands) == 2 and commands[0].endswith("python -m mjsoccer.train")
  ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
  assert commands[1] == ci


def test_every_relative_link_in_the_docs_resolves():
  broken = []
  for doc in _docs():
    for target in LINK.findall(doc.read_text()):
      if re.match(r"[a-z]+:", target) or target.startswith("#"):
        continue
      path = (doc.parent / target.split("#", 1)[0]).resolve()
      if not path.exists():
        broken.append(f"{doc.relative_to(ROOT)}: {target}")
  assert not broken, broken


def test_the_docs_speak_to_a_reader_not_of_the_projects_history():
  found = [f"{doc.relative_to(ROOT)}:{number}: {line.strip()[:80]}"
           for doc in _docs() for number, line in enumerate(doc.read_text().splitlines(), 1)
           if HISTORY.search(line)]
  assert not found, found
