"""The documents say what the code does: generated tables current, links and commands real.

README.md is a user's guide, docs/ holds the design, the parameter tables and the figures;
each check here fails with the command or the file that fixes it.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from hysteresis_control.cli import SUBCOMMANDS

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
README = (ROOT / "README.md").read_text()


def _generator():
    spec = importlib.util.spec_from_file_location("generate_parameters",
                                                  ROOT / "docs" / "generate_parameters.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_parameter_tables_document_is_current():
    generator = _generator()
    assert generator.PATH.read_text() == generator.render(), \
        "regenerate it: python docs/generate_parameters.py"


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.name)
def test_relative_links_resolve(path):
    text = path.read_text()
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if "://" in target or not re.fullmatch(r"[\w./-]*[./][\w./-]*", target):
            continue  # a web address, or math such as F_r[u](k)
        assert (path.parent / target).exists(), f"{path.name} links to missing {target}"


def test_readme_is_a_guide_not_a_log():
    assert len(README.encode()) < 13 * 1024, "README.md is a user's guide; figures go to docs/"
    for path in (ROOT / "README.md", ROOT / "docs" / "benchmarks.md"):
        stamps = re.findall(r"\b\d{1,2}:\d{2}(?:[–-]\d{1,2}:\d{2})? UTC\b", path.read_text())
        assert not stamps, f"{path.name}: measurements by time of day {stamps[:3]}; give the latest"


def test_readme_quick_start_is_the_two_make_targets():
    makefile = (ROOT / "Makefile").read_text()
    for target in ("run", "test"):
        assert f"make {target}" in README
        assert re.search(rf"^{target}:", makefile, re.M), target


def test_readme_commands_exist():
    used = set(re.findall(r"hysteresis-control (\w+)", README))
    assert used, "the README shows no command"
    assert used <= set(SUBCOMMANDS), f"not subcommands: {used - set(SUBCOMMANDS)}"


def test_readme_executables_exist():
    setup = (ROOT / "setup.py").read_text()
    table = README[README.index("## Nodes and topics"):]
    table = table[:table.index("\n\n", table.index("| executable"))]
    for exe in re.findall(r"^\| `(\w+)`", table, re.M):
        assert f'"{exe}":' in setup, f"{exe} is not an executable of setup.py"


#: Files that may still name the brief the package was started from (not in the repository).
def test_code_cites_documents_that_exist():
    citing = sorted(str(p.relative_to(ROOT)) for folder in ("hysteresis_control", "test", "launch",
                                                            "benchmarks", "docs", "config")
                    for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".md", ".yaml")
                    and "DESIGN.md" in p.read_text(errors="replace"))
    citing = [p for p in citing if p != "test/test_docs.py"]
    assert not citing, f"DESIGN.md is not in the repository; cite docs/design.md: {citing}"
