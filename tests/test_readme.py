"""The examples of the README and of the docs' Markdown pages work as written.

The pages checked: ``README.md`` and every ``docs/**/*.md`` written by hand (not the generated
``docs/api``, ``docs/gallery``, nor ``docs/_build``). Block ids are ``PAGE:LINE``.

* Every ```python block runs, as it stands, in a fresh interpreter whose working directory is an
  empty temporary directory (so a block that reads a file must make it first). A block may be
  skipped only by an explicit ``<!-- readme-test: skip REASON -->`` on the line right before its
  fence; the reason is printed and shows in pytest's summary.
* Every ``aquarom ...`` command named in a ```bash block exists: each word of its command path is a
  sub-command of the group before it (resolved through click, nothing is run), each ``--option``
  it uses is an option of that command, and none of it goes through a deprecated alias.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
GENERATED = ("_build", "api", "gallery")  # docs/ folders written by the docs build


def pages() -> list[Path]:
    """README.md and the docs' hand-written Markdown pages."""
    docs = sorted(p for p in (ROOT / "docs").rglob("*.md") if p.relative_to(ROOT / "docs").parts[0] not in GENERATED)
    return [README, *docs]


SKIP = re.compile(r"^\s*<!--\s*readme-test:\s*skip\b\s*(.*?)\s*-->\s*$")
TIMEOUT_S = 120


@dataclass(frozen=True)
class Block:
    lang: str
    line: int  # 1-based line of the opening fence
    code: str
    skip: str | None  # the reason, when marked to be skipped
    page: str = "README.md"  # the page, relative to the repository root

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(text: str, page: str = "README.md") -> list[Block]:
    """The fenced code blocks of a markdown text, with the skip marker right before each."""
    out: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)```+\s*([\w+-]*)", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(2).lower()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith("```"):
            j += 1
        skip = SKIP.match(lines[start - 1]) if start > 0 else None
        reason = (skip.group(1) or "no reason given") if skip else None
        out.append(Block(lang, start + 1, "\n".join(lines[start + 1 : j]) + "\n", reason, page))
        i = j + 1
    return out


README_BLOCKS = blocks(README.read_text(encoding="utf-8"))
ALL_BLOCKS = [b for p in pages() for b in blocks(p.read_text(encoding="utf-8"), p.relative_to(ROOT).as_posix())]
PYTHON = [b for b in ALL_BLOCKS if b.lang in ("python", "py")]
BASH = [b for b in ALL_BLOCKS if b.lang in ("bash", "sh", "shell", "console")]


@pytest.mark.slow
@pytest.mark.parametrize("block", PYTHON, ids=[b.where for b in PYTHON])
def test_python_block_runs(block: Block, tmp_path: Path) -> None:
    if block.skip is not None:
        print(f"{block.where}: skipped: {block.skip}")
        pytest.skip(f"{block.where}: {block.skip}")
    script = tmp_path / "readme_block.py"
    script.write_text(block.code, encoding="utf-8")
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    try:
        proc = subprocess.run(
            [sys.executable, script.name], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{block.where}: the python block ran past {TIMEOUT_S} s", pytrace=False)
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-15:])
        pytest.fail(
            f"{block.where}: the python block exits with status {proc.returncode} "
            f"(run in an empty temporary directory):\n{tail}",
            pytrace=False,
        )


# -- the aquarom commands in the bash blocks ---------------------------------------------------------


@dataclass(frozen=True)
class Invocation:
    line: int  # line in the page
    words: tuple[str, ...]  # what follows "aquarom"
    page: str = "README.md"


def invocations(block: Block) -> list[Invocation]:
    """Every ``aquarom ...`` (or ``.venv/bin/aquarom ...``) command in a shell block."""
    out: list[Invocation] = []
    lines = block.code.splitlines()
    k = 0
    while k < len(lines):
        first = k
        text = lines[k]
        while text.rstrip().endswith("\\") and k + 1 < len(lines):  # continuation lines
            k += 1
            text = text.rstrip()[:-1] + " " + lines[k]
        k += 1
        try:
            tokens = shlex.split(text, comments=True)
        except ValueError:
            tokens = text.split()
        command: list[str] = []
        for tok in [*tokens, "&&"]:
            if tok in ("&&", "||", ";", "|"):
                if command and (command[0] == "aquarom" or command[0].endswith("/aquarom")):
                    out.append(Invocation(block.line + 1 + first, tuple(command[1:]), block.page))
                command = []
            else:
                command.append(tok)
    return out


INVOCATIONS = [inv for b in BASH for inv in invocations(b)]


def _root() -> Any:
    import typer

    from aquarom.cli import app

    return typer.main.get_command(app)


def _is_group(cmd: Any) -> bool:
    # duck-typed: Typer >= 0.17 ships its own copy of click, whose groups are not click.Group
    return hasattr(cmd, "get_command") and hasattr(cmd, "list_commands")


def resolve(words: tuple[str, ...]) -> tuple[list[str], Any, list[str], list[str]]:
    """``(command path, the command it ends on or None, problems, deprecated parts)``."""
    cmd = _root()
    path = ["aquarom"]
    deprecated: list[str] = []
    rest = list(words)
    while _is_group(cmd) and rest and not rest[0].startswith("-"):
        word = rest.pop(0)
        ctx = cmd.context_class(cmd, info_name=path[-1])
        sub = cmd.get_command(ctx, word)
        if sub is None:
            known = ", ".join(
                sorted(n for n in cmd.list_commands(ctx) if not getattr(cmd.get_command(ctx, n), "hidden", False))
            )
            return path, None, [f"'{' '.join(path)}' has no command '{word}' (it has: {known})"], deprecated
        path.append(word)
        if getattr(sub, "deprecated", False):
            deprecated.append(" ".join(path))
        cmd = sub
    problems: list[str] = []
    known_opts = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)} | {"--help"}
    for tok in rest:
        if tok.startswith("--"):
            opt = tok.split("=", 1)[0]
            if opt not in known_opts:
                problems.append(f"'{' '.join(path)}' has no option {opt}")
    if path == ["aquarom", "reproduce"]:
        _check_targets(cmd, rest, problems, deprecated)
    return path, cmd, problems, deprecated


def _check_targets(cmd: Any, args: list[str], problems: list[str], deprecated: list[str]) -> None:
    """``aquarom reproduce TARGET...``: each is a target, a deprecated target alias, or a claim id."""
    from aquarom import reproduce as rp
    from aquarom.errors import AquaromError

    ctx = cmd.make_context("reproduce", list(args), resilient_parsing=True)
    for name in ctx.params.get("targets") or []:
        if name in rp.TARGET_ALIASES:
            deprecated.append(f"target {name!r} (now {rp.TARGET_ALIASES[name]!r})")
        elif name != "all" and name not in rp.TARGETS:
            try:
                rp.find_claim(name)
            except AquaromError as exc:
                problems.append(str(exc))


def test_readme_has_blocks_to_check() -> None:
    # the two tests below would pass vacuously if the extraction broke
    assert len(PYTHON) >= 3 and len(BASH) >= 3 and len(INVOCATIONS) >= 10
    # the README's quick starts: one python block per family, each run above
    readme_py = [b.code for b in README_BLOCKS if b.lang == "python"]
    for family in ("aquarom.aqua", "aquarom.swimmer", "aquarom.quadruped"):
        assert any(family in code for code in readme_py), f"the README has no quick start of {family}"
    # the docs' family guides are checked too
    assert {b.page for b in PYTHON} >= {"README.md", "docs/guides/aqua.md", "docs/guides/swimmer.md"}


def test_bash_commands_exist() -> None:
    problems = [
        f"{inv.page}:{inv.line}: aquarom {' '.join(inv.words)}\n      {p}"
        for inv in INVOCATIONS
        for p in resolve(inv.words)[2]
    ]
    if problems:
        pytest.fail(
            f"{len(problems)} problem(s) in the aquarom commands of the README and the docs:\n  "
            + "\n  ".join(problems),
            pytrace=False,
        )


def test_bash_commands_use_no_deprecated_alias() -> None:
    used = [
        f"{inv.page}:{inv.line}: aquarom {' '.join(inv.words)}  (deprecated: {', '.join(d)})"
        for inv in INVOCATIONS
        if (d := resolve(inv.words)[3])
    ]
    if used:
        pytest.fail(
            f"{len(used)} command(s) of the README and the docs go through a deprecated CLI alias:\n  "
            + "\n  ".join(used),
            pytrace=False,
        )


def test_the_extraction_sees_commands_and_markers() -> None:
    text = (
        "<!-- readme-test: skip needs a robot -->\n```python\nimport robot\n```\n\n"
        "```bash\naquarom aqua simulate --axis roll \\\n    --command 50   # a comment\n"
        "python -m venv .venv && .venv/bin/aquarom reproduce all --out results\n```\n"
    )
    py, sh = blocks(text)
    assert (py.lang, py.skip, py.code) == ("python", "needs a robot", "import robot\n")
    got = [(i.line, i.words) for i in invocations(sh)]
    assert got == [
        (7, ("aqua", "simulate", "--axis", "roll", "--command", "50")),
        (9, ("reproduce", "all", "--out", "results")),
    ]
    assert resolve(("aqua", "simulate", "--axis", "roll"))[2] == []
    assert resolve(("aqua", "no-such-command"))[2]
    assert resolve(("aqua", "simulate", "--no-such-option"))[2]
    assert resolve(("reproduce", "--quick", "no-such-target", "--out", "x"))[2]
    assert resolve(("reproduce", "aqua", "--out", "x"))[2:] == ([], [])
