"""The README and docs/ hold together: links resolve, the front door stays short, the CLI and node
tables name what the code has, and no file points outside the repository. Pure Python, no ROS."""
import argparse
import ast
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted([README, *(ROOT / "docs").rglob("*.md")])
README_MAX_LINES = 200

# Built from parts so this file does not contain what it looks for.
FORBIDDEN_NEEDLES = (".." + "/shared", "DESIGN" + ".md", "REFERENCE" + ".md")
BINARY_SUFFIXES = {".png", ".jpg", ".jpeg", ".gif", ".pt", ".onnx", ".mcap", ".db3", ".pdf", ".zip", ".gz"}

FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
INLINE_CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
EXTERNAL = ("http://", "https://", "mailto:")


def prose(text: str) -> str:
    """Markdown without code blocks and code spans, where link syntax is literal text."""
    return INLINE_CODE.sub("", FENCE.sub("", text))


def links(path: Path) -> list[str]:
    return [m.group(1) for m in LINK.finditer(prose(path.read_text(encoding="utf-8")))]


def local_links(path: Path):
    """(target file, anchor or '') for every relative link and image of a markdown file."""
    for target in links(path):
        if target.startswith(EXTERNAL) or target.startswith("#"):
            continue
        file_part, _, anchor = target.partition("#")
        yield (path.parent / file_part).resolve(), anchor


def heading_slugs(path: Path) -> set[str]:
    """GitHub's anchors for a markdown file's headings."""
    slugs = set()
    for line in FENCE.sub("", path.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            title = m.group(1).replace("`", "").lower()
            slugs.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return slugs


def section(text: str, title: str) -> str:
    """The body of the `## title` section of a markdown text."""
    m = re.search(rf"^## {re.escape(title)}\s*$(.*?)(?=^## |\Z)", text, re.MULTILINE | re.DOTALL)
    assert m, f"README has no '## {title}' section"
    return m.group(1)


def table_rows(text: str) -> list[list[str]]:
    """Cells of every markdown table row in `text`, header and separator rows left out."""
    rows = []
    for line in text.splitlines():
        if not line.startswith("|"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if all(re.fullmatch(r":?-+:?", c) for c in cells):
            continue
        rows.append(cells)
    return rows[1:] if rows else rows  # the first row is the header


def code_spans(cell: str) -> list[str]:
    return [s.replace("\\|", "|") for s in re.findall(r"`([^`]+)`", cell)]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_image_resolves(doc):
    missing = [str(target.relative_to(ROOT)) if target.is_relative_to(ROOT) else str(target)
               for target, _ in local_links(doc) if not target.exists()]
    assert missing == [], f"{doc.relative_to(ROOT)} links to missing files"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_anchor_into_a_markdown_file_names_a_heading(doc):
    text_links = [(doc, anchor[1:]) for anchor in links(doc) if anchor.startswith("#")]
    text_links += [(t, a) for t, a in local_links(doc) if a and t.suffix == ".md" and t.exists()]
    broken = [f"{t.name}#{a}" for t, a in text_links if a not in heading_slugs(t)]
    assert broken == [], f"{doc.relative_to(ROOT)} links to headings that do not exist"


def test_readme_is_short_and_starts_with_the_two_commands():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES
    head = "\n".join(lines[:10])
    assert "make demo" in head and "make test" in head
    assert head.index("make demo") < head.index("make test")


def repository_text_files() -> list[Path]:
    """Tracked files and untracked ones git does not ignore (new docs), binaries left out."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                             capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = []
    for name in sorted(set(out.decode().split("\0")) - {""}):
        path = ROOT / name
        if path.suffix.lower() in BINARY_SUFFIXES or not path.is_file():
            continue
        files.append(path)
    return files


def test_no_file_points_outside_the_repository():
    offences = []
    for path in repository_text_files():
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary
        text = data.decode("utf-8", errors="replace")
        offences += [f"{path.relative_to(ROOT)}: {needle}" for needle in FORBIDDEN_NEEDLES if needle in text]
    assert offences == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_docs_speak_to_users_not_about_the_project_history(doc):
    text = doc.read_text(encoding="utf-8")
    assert not re.search(r"\bwork item\b|\bissue #?\d+\b", text, re.IGNORECASE)


# -- the command-line table -------------------------------------------------------------------

def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def command_paths(parser: argparse.ArgumentParser, prefix: tuple[str, ...]) -> set[tuple[str, ...]]:
    """Every leaf command, e.g. ('ganav', 'bench', 'nav')."""
    subs = subcommands(parser)
    if not subs:
        return {prefix}
    return set().union(*(command_paths(p, (*prefix, name)) for name, p in subs.items()))


@pytest.fixture(scope="module")
def parsers() -> dict[str, argparse.ArgumentParser]:
    from ganav_core.cli import build_parser as ganav_parser
    from ganav_ros.cli import build_parser as ganav_ros_parser

    return {"ganav": ganav_parser(), "ganav-ros": ganav_ros_parser()}


def readme_commands() -> list[str]:
    rows = table_rows(section(README.read_text(encoding="utf-8"), "Command line"))
    commands = [code_spans(row[0])[0] for row in rows if code_spans(row[0])]
    assert commands, "the README's command table is empty"
    return commands


def resolve(parser: argparse.ArgumentParser, words: list[str], prefix: tuple[str, ...]):
    """(command path, parser) for each alternative a table entry names (`bench model|sim`)."""
    subs = subcommands(parser)
    if not subs:
        return [(prefix, parser)]
    assert words and not words[0].startswith(("-", "[")), f"{' '.join(prefix)}: no subcommand named"
    found = []
    for name in words[0].split("|"):
        assert name in subs, f"'{' '.join((*prefix, name))}' is not a command (there are {sorted(subs)})"
        found += resolve(subs[name], words[1:], (*prefix, name))
    return found


def test_every_command_in_the_readme_table_exists_with_its_flags(parsers):
    for command in readme_commands():
        program, *words = command.split()
        assert program in parsers, f"{command}: unknown program {program}"
        for path, parser in resolve(parsers[program], words, (program,)):
            known = {s for action in parser._actions for s in action.option_strings}
            unknown = sorted(set(re.findall(r"(?<![\w-])--?[a-z][\w-]*", command)) - known)
            assert unknown == [], f"{' '.join(path)} has no {', '.join(unknown)}"


def test_the_readme_table_lists_every_command(parsers):
    listed = set()
    for command in readme_commands():
        program, *words = command.split()
        listed |= {path for path, _ in resolve(parsers[program], words, (program,))}
    every = set().union(*(command_paths(p, (name,)) for name, p in parsers.items()))
    assert sorted(" ".join(p) for p in every - listed) == []


# -- the node tables --------------------------------------------------------------------------

def console_script_nodes() -> set[str]:
    """The setup.py console scripts that run a node: `<name> = ganav_ros.<name>:main`."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    scripts = [node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
               and isinstance(node.value, str) and re.fullmatch(r"\S+ = [\w.]+:\w+", node.value)]
    assert scripts, "setup.py names no console scripts"
    nodes = set()
    for script in scripts:
        name, target = (s.strip() for s in script.split("="))
        if target == f"ganav_ros.{name}:main":
            nodes.add(name)
    return nodes


def readme_node_tables() -> tuple[list[list[str]], list[list[str]]]:
    """(topic rows, parameter rows) of the README's Nodes section, the node name carried down."""
    body = section(README.read_text(encoding="utf-8"), "Nodes")
    tables = [t for t in re.split(r"\n\s*\n", body) if t.lstrip().startswith("|")]
    assert len(tables) == 2, "the Nodes section should hold a topic table and a parameter table"
    out = []
    for table in tables:
        rows, node = [], ""
        for row in table_rows(table):
            node = code_spans(row[0])[0] if code_spans(row[0]) else node
            rows.append([node, *row[1:]])
        out.append(rows)
    return out[0], out[1]


def test_readme_node_table_names_the_console_scripts():
    topics, parameters = readme_node_tables()
    assert {row[0] for row in topics} == console_script_nodes()
    assert {row[0] for row in parameters} == console_script_nodes()


def test_readme_key_parameters_are_real_parameters():
    from ganav_ros import node_configs
    from ganav_ros.params import flatten

    configs = {"segmentation_node": node_configs.SegmentationNodeConfig,
               "costmap_node": node_configs.CostmapNodeConfig,
               "planner_node": node_configs.PlannerNodeConfig,
               "sim_node": node_configs.SimNodeConfig}
    _, parameters = readme_node_tables()
    unknown = []
    for node, cell, *_ in parameters:
        known = set(flatten(configs[node]))
        unknown += [f"{node}.{name}" for name in code_spans(cell) if "<" not in name and name not in known]
    assert unknown == []
