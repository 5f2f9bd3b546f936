"""Run the code of a documentation page: its fenced blocks, in order, in a temporary directory.

- ```` ```toml title="FILE" ```` blocks are written to FILE;
- ```` ```python ```` blocks are executed, all blocks of a page in one namespace;
- ```` ```console ```` blocks are run: each ``$ beamtrack ...`` line is the real command (the
  typer app, in this process), and the lines below it, up to the next ``$``, must appear in
  its output. A command must exit 0.

Other blocks (``sh``, ``text``, ...) are shown, not run. The directory has a ``scenarios`` link
to the shipped scenarios, as the repository's top directory has, so a page's commands run as
they would there.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from cli.main import app

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

_FENCE = re.compile(r"^(?P<indent> *)```(?P<info>[^`]*)$")
_TITLE = re.compile(r'title="(?P<title>[^"]+)"')


@dataclass(frozen=True)
class Block:
    """One fenced code block: its language, its ``title`` attribute, its text and the line
    (1-based) of its opening fence."""

    lang: str
    title: str
    text: str
    line: int


def blocks(markdown: str) -> list[Block]:
    """The fenced code blocks of a Markdown text (indented ones, inside lists, dedented)."""
    out: list[Block] = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if m is None:
            i += 1
            continue
        indent, info = len(m.group("indent")), m.group("info").strip()
        lang = info.split(" ", 1)[0] if info else ""
        title = t.group("title") if (t := _TITLE.search(info)) else ""
        start = i
        body: list[str] = []
        i += 1
        while i < len(lines) and lines[i].strip() != "```":
            line = lines[i]
            body.append(line[indent:] if line.startswith(" " * indent) else line.lstrip())
            i += 1
        if i == len(lines):
            raise ValueError(f"line {start + 1}: unclosed code fence")
        out.append(Block(lang, title, "\n".join(body) + "\n", start + 1))
        i += 1
    return out


def run_command(line: str, expected: list[str], where: str) -> str:
    """Run one ``beamtrack`` command line; its output must contain each expected line."""
    argv = shlex.split(line)
    assert argv and argv[0] == "beamtrack", f"{where}: only beamtrack commands run: {line!r}"
    result = CliRunner().invoke(app, argv[1:])
    output = result.output
    assert result.exit_code == 0, f"{where}: `{line}` exited {result.exit_code}:\n{output}"
    for want in expected:
        assert want in output, f"{where}: `{line}` did not print {want!r}:\n{output}"
    return output


def run_console(block: Block, where: str) -> int:
    """Run every command of a console block; the number of commands."""
    commands: list[tuple[str, list[str]]] = []
    for raw in block.text.splitlines():
        if raw.startswith("$ "):
            commands.append((raw[2:], []))
        elif raw.strip():
            assert commands, f"{where}: output before any command"
            commands[-1][1].append(raw.strip())
    for line, expected in commands:
        run_command(line, expected, where)
    return len(commands)


def run_page(page: Path, directory: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Run the blocks of ``page`` in ``directory``; how many of each kind ran."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "scenarios").symlink_to(ROOT / "scenarios")
    monkeypatch.chdir(directory)
    monkeypatch.delenv("BEAMTRACK_RESULTS", raising=False)
    monkeypatch.delenv("BEAMTRACK_SCENARIOS", raising=False)
    namespace: dict[str, Any] = {"__name__": "__docs__"}
    ran = {"python": 0, "console": 0, "file": 0}
    for block in blocks(page.read_text()):
        where = f"{page.relative_to(ROOT) if page.is_relative_to(ROOT) else page}:{block.line}"
        if block.lang == "toml" and block.title:
            (directory / block.title).write_text(block.text)
            ran["file"] += 1
        elif block.lang == "python":
            exec(compile(block.text, where, "exec"), namespace)
            ran["python"] += 1
        elif block.lang == "console":
            ran["console"] += run_console(block, where)
    return ran
