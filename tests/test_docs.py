"""The README matches the code: its Quick start, its command table and its layout (issue 17)."""

from __future__ import annotations

import argparse
import re

import pytest

from trials.cli import build_parser


@pytest.fixture(scope="module")
def readme(repo_root) -> str:
    return (repo_root / "README.md").read_text()


def _section(text: str, title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert match, f"README has no '## {title}'"
    return match.group(1)


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_the_readme_is_short_and_opens_with_two_commands(readme):
    assert len(readme.splitlines()) <= 300
    block = re.search(r"```bash\n(.*?)```", _section(readme, "Quick start"), re.S)
    assert block and block.group(1).strip().splitlines() == ["make trial", "make test"]


def test_the_command_table_lists_every_walker_subcommand_and_no_other(readme):
    rows = re.findall(r"^\| `walker ([a-z-]+)", _section(readme, "The `walker` command"), re.M)
    rows += re.findall(r"^\| `walker [a-z-]+`, `walker ([a-z-]+)`", _section(readme, "The `walker` command"),
                       re.M)
    sub = _subcommands(build_parser())
    assert set(rows) == set(sub)
    # the two-word commands name their own subcommands
    for name in ("energy", "tracking"):
        assert name in _subcommands(sub["reproduce"])
    can_tools = re.search(r"`walker can ([a-z|\\-]+)", readme).group(1).replace("\\", "").split("|")
    assert set(can_tools) == set(_subcommands(sub["can"]))


def test_the_layout_names_every_package_folder(readme, repo_root):
    layout = _section(readme, "Layout")
    folders = {p.parent.name for p in repo_root.glob("*/__init__.py")}
    listed = set(re.findall(r"^([a-z_]+)/ ", layout, re.M))
    assert folders <= listed
    assert all((repo_root / name).is_dir() for name in listed)
