"""The README and docs/ stay true to the code: every ``palmgrasp ...`` line in them parses with
the real command line, and every repository path, dotted module name and relative link in
them exists.

A command line is a line inside a fenced code block that starts (after optional whitespace and
an optional ``$ `` prompt) with ``palmgrasp `` or ``.venv/bin/palmgrasp ``, or such a line with
a ``$ `` prompt outside a code block. A trailing ``# comment`` and anything after a shell
operator (``|``, ``&&``, ``;``, ``>``) are dropped; a line ending in ``\\`` continues on the
next. Each line is parsed with ``diagrams.cli._parser()``, which runs nothing. ``palmgrasp train
MODEL ...`` lines name a model of ``diagrams.cli.TRAINERS``, and where the trainer's module has
a ``parser()`` (a function returning its argparse parser without training) its options are
parsed with that too; a trainer's ``main`` is never called, since it would train.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import re
import shlex
import sys
import types
from pathlib import Path

import pytest

from diagrams.cli import TRAINERS, _parser

ROOT = Path(__file__).parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND = re.compile(r"^\s*(?:\$\s+)?(?:\.venv/bin/)?palmgrasp\s")
PROMPTED = re.compile(r"^\s*\$\s+(?:\.venv/bin/)?palmgrasp\s")
SHELL_OPERATORS = {"|", "||", "&", "&&", ";", ">", ">>", "<", ">&"}
PACKAGES = ("hand_models", "object_models", "learned", "diagrams", "mujoco_judge")
TOP_FOLDERS = (*PACKAGES, "benchmarks", "notebooks", "tests", "docs", "results")


def command_lines(text: str) -> list[tuple[int, str]]:
    """(line number, command) of every command line of a Markdown text (see the module doc);
    a continued command is numbered by its first line."""
    found, in_fence, lines = [], False, text.splitlines()
    number = 0
    while number < len(lines):
        line, start = lines[number], number + 1
        number += 1
        if line.strip().startswith(("```", "~~~")):
            in_fence = not in_fence
            continue
        if not (COMMAND if in_fence else PROMPTED).match(line):
            continue
        while line.rstrip().endswith("\\") and number < len(lines):
            line = line.rstrip()[:-1] + " " + lines[number]
            number += 1
        found.append((start, line))
    return found


def words(command: str) -> list[str]:
    """The command's arguments after ``palmgrasp``: shell words, without the prompt, a trailing
    comment or anything after a shell operator."""
    lexer = shlex.shlex(command.strip().removeprefix("$").strip(), posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    tokens = list(lexer)
    for index, token in enumerate(tokens):
        if token in SHELL_OPERATORS:
            tokens = tokens[:index]
            break
    assert tokens and tokens[0].endswith("palmgrasp"), command
    return tokens[1:]


def parse(argv: list[str], where: str, parser=None):
    """``parser`` (default: the CLI's) on ``argv``; a bad line fails the test naming ``where``."""
    parser = parser or _parser()
    try:
        return parser.parse_args(argv)
    except SystemExit as exit_:
        if exit_.code == 0 and ("-h" in argv or "--help" in argv):
            return None
        pytest.fail(f"{where}: `palmgrasp {shlex.join(argv)}` does not parse (argparse exit {exit_.code}; its "
                    f"message is above)", pytrace=False)


def check_command(command: str, where: str) -> None:
    argv = words(command)
    args = parse(argv, where)
    if args is None or args.command != "train":
        return
    if args.model not in TRAINERS:
        pytest.fail(f"{where}: `palmgrasp train {args.model}`: no such trainer (known: {sorted(TRAINERS)})",
                    pytrace=False)
    module = importlib.import_module(TRAINERS[args.model])
    if hasattr(module, "parser"):
        parse(list(args.options), f"{where} (the options of {TRAINERS[args.model]})", module.parser())


def all_command_lines():
    for path in DOCUMENTS:
        for number, command in command_lines(path.read_text()):
            yield pytest.param(command, id=f"{path.relative_to(ROOT)}:{number}")


@pytest.mark.parametrize("command", list(all_command_lines()))
def test_a_command_line_of_the_docs_parses(command, request):
    check_command(command, request.node.callspec.id)


def test_the_readme_and_the_command_reference_have_command_lines():
    assert any("grasp --mesh" in line for _, line in command_lines((ROOT / "README.md").read_text()))
    assert len(command_lines((ROOT / "docs" / "commands.md").read_text())) >= 15


def test_command_lines_are_found_in_fences_and_after_a_prompt_only():
    text = "\n".join([
        "palmgrasp is the project (prose, not a command)",
        "$ palmgrasp list methods",
        "```",
        "source .venv/bin/activate",
        "palmgrasp grasp --mesh mug.stl \\",
        "    --scale 0.001   # millimetres",
        "  $ .venv/bin/palmgrasp list objects | head",
        "```",
        "palmgrasp demo --bogus",
    ])
    found = command_lines(text)
    assert [n for n, _ in found] == [2, 5, 7]
    assert words(found[1][1]) == ["grasp", "--mesh", "mug.stl", "--scale", "0.001"]
    assert words(found[2][1]) == ["list", "objects"]


@pytest.mark.parametrize("command", [
    "palmgrasp grasp --mesh a.stl --bogus",  # an option that does not exist
    "palmgrasp eval --method heuristic --split seen|unseen --objects 3 --out x",  # not a choice
    "palmgrasp list everything",
    "palmgrasp train nothing --out x",
    "palmgrasp grasp --mesh a.stl --cloud b.ply",  # mutually exclusive
])
def test_a_bad_command_line_fails(command):
    with pytest.raises(pytest.fail.Exception, match="README.md:1"):
        check_command(command, "README.md:1")


def test_a_train_line_is_parsed_with_the_trainers_parser_where_it_has_one(monkeypatch):
    def parser():
        trainer = argparse.ArgumentParser(prog="palmgrasp train fake")
        trainer.add_argument("--out", required=True)
        return trainer

    module = types.ModuleType("fake_trainer")
    module.parser = parser
    monkeypatch.setitem(sys.modules, "fake_trainer", module)
    monkeypatch.setitem(TRAINERS, "fake", "fake_trainer")
    check_command("palmgrasp train fake --out runs/fake", "docs/commands.md:1")
    with pytest.raises(pytest.fail.Exception, match=r"docs/commands.md:2 \(the options of fake_trainer\)"):
        check_command("palmgrasp train fake --out runs/fake --bogus", "docs/commands.md:2")


# Repository paths (``diagrams/station/config.py``, ``learned/weights/tactile_refiner*/``,
# ``grasp_<k>.png`` templates as ``*``), dotted names of our packages
# (``diagrams.runs.own_object.grasp_own_object``) and relative Markdown links.
PATH = re.compile(r"(?<![\w/.~$-])(?:" + "|".join(TOP_FOLDERS) + r")/[\w./*<>{},-]*")
DOTTED = re.compile(r"(?<![\w./-])(?:" + "|".join(PACKAGES) + r")(?:\.[A-Za-z_]\w*)+")
LINK = re.compile(r"\]\(([^)\s]+)\)")


def expand(pattern: str) -> list[str]:
    """One level of shell braces: ``a/{b,c}`` -> ``a/b``, ``a/c``; ``<name>`` -> ``*``."""
    pattern = re.sub(r"<[^>]*>", "*", pattern)
    brace = re.search(r"\{([^{}]*)\}", pattern)
    if brace is None:
        return [pattern]
    return [p for part in brace.group(1).split(",")
            for p in expand(pattern[:brace.start()] + part + pattern[brace.end():])]


def mentions(path: Path):
    text = path.read_text()
    for kind, regex in (("path", PATH), ("name", DOTTED)):
        for match in regex.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            yield kind, match.group(0).rstrip(".,:;"), line
    for match in LINK.finditer(text):
        target = match.group(1)
        if "://" not in target and not target.startswith("mailto:"):
            yield "link", target, text.count("\n", 0, match.start()) + 1


def defines(module: Path, name: str) -> bool:
    """Whether ``module`` binds ``name``: a function, class, assignment or import anywhere in it."""
    for node in ast.walk(ast.parse(module.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name:
            return True
        if isinstance(node, (ast.Import, ast.ImportFrom)) and \
                any((alias.asname or alias.name).split(".")[0] == name for alias in node.names):
            return True
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            return True
    return False


def anchors(document: Path) -> set[str]:
    """The heading anchors GitHub makes of a Markdown file: lower case, punctuation dropped,
    spaces to hyphens."""
    text = re.sub(r"^```.*?^```", "", document.read_text(), flags=re.MULTILINE | re.DOTALL)
    return {re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
            for heading in re.findall(r"^#{1,6} (.+)$", text, re.MULTILINE)}


def missing(kind: str, mention: str, document: Path) -> str | None:
    if kind == "link":
        target, _, anchor = mention.partition("#")
        linked = document.parent / target if target else document
        if not linked.exists():
            return "no such file"
        if anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            return f"no heading '#{anchor}' in {linked.name}"
        return None
    if kind == "path":
        if not all(list(ROOT.glob(p.rstrip("/"))) or (ROOT / p).exists() for p in expand(mention)):
            return "no such path"
        return None
    parts = mention.split(".")
    for end in range(len(parts), 0, -1):
        base = ROOT.joinpath(*parts[:end])
        module = base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"
        if module.is_file():
            rest = parts[end:]
            if rest and not defines(module, rest[0]):
                what = "module or name" if module.name == "__init__.py" else "name"
                return f"no {what} '{rest[0]}' in {'.'.join(parts[:end])}"
            return None
    return "no such module"


def all_mentions():
    for document in DOCUMENTS:
        for kind, mention, line in dict.fromkeys(mentions(document)):
            yield pytest.param(kind, mention, document, id=f"{document.relative_to(ROOT)}:{line}:{kind}:{mention}")


@pytest.mark.parametrize("kind, mention, document", list(all_mentions()))
def test_a_path_or_module_the_docs_name_exists(kind, mention, document):
    problem = missing(kind, mention, document)
    assert problem is None, f"{document.relative_to(ROOT)}: {kind} `{mention}`: {problem}"


def test_a_stale_path_is_found(tmp_path):
    document = tmp_path / "README.md"
    assert missing("path", "diagrams/protocol.py", document) == "no such path"
    assert missing("name", "diagrams.station.probe", document) == "no module or name 'probe' in diagrams.station"
    assert missing("name", "diagrams.protocol_v0", document) == "no module or name 'protocol_v0' in diagrams"
    assert missing("name", "diagrams.methods.registry.NO_SUCH_NAME", document) is not None
    assert missing("path", "tests/data/grasp_sample/{heuristic,force-closure}", document) is None
    assert missing("name", "diagrams.methods.registry.DEFAULT_METHOD", document) is None
    document.write_text("# Set-up\n\n## `palmgrasp grasp --mesh`: your own object\n")
    assert missing("link", "#set-up", document) is None
    assert missing("link", "#palmgrasp-grasp---mesh-your-own-object", document) is None
    assert missing("link", "#no-such-heading", document) == "no heading '#no-such-heading' in README.md"
    assert missing("link", "docs/nothing.md", document) == "no such file"
