"""CI runs every command the documentation shows, on a plain install: keep them in step.

The documentation is README.md (one screen) and the pages under docs/. Every command and option
of the command line is shown in them and run by `.ci/readme-commands`, which also runs every
console block of the pages through docs/runpages.py (the tutorial's pages are replayed by
tests/unit/knowledge/test_tutorial.py). A command the documentation shows but CI never runs in an
extra-less install is where an undeclared dependency hides (`platformdirs` did, behind the test
extras).
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import click

from sfxeh.cli import main

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
README = (REPO / "README.md").read_text(encoding="utf-8")
SCRIPT = (REPO / ".ci" / "readme-commands").read_text(encoding="utf-8")
CI = (REPO / ".ci" / "run").read_text(encoding="utf-8")
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)
DOCUMENTATION = README + "".join(p.read_text(encoding="utf-8") for p in PAGES)


def _runpages():
    spec = importlib.util.spec_from_file_location("runpages", DOCS / "runpages.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("runpages", module)
    spec.loader.exec_module(module)
    return module


runpages = _runpages()


def _commands() -> list[tuple[str, ...]]:
    """Every command and sub-command of the `sfxeh` group, as words."""
    out: list[tuple[str, ...]] = []
    for name, command in main.commands.items():
        out.append((name,))
        if isinstance(command, click.Group):
            out.extend((name, sub) for sub in command.commands)
    return out


def _console_commands() -> list[str]:
    """Every command of every console block of the pages (the tutorial's included)."""
    return [command for page in PAGES
            for step in runpages.read_steps(page.read_text(encoding="utf-8"), page.name)
            if isinstance(step, runpages.Console) for command, _ in step.commands]


def test_every_command_is_documented_and_run_by_ci() -> None:
    for words in _commands():
        spelled = " ".join(words)
        assert re.search(rf"sfxeh {spelled}\b", DOCUMENTATION), (
            f"the documentation never shows sfxeh {spelled}")
        assert re.search(rf'"\$sfxeh" {spelled}\b', SCRIPT), (
            f".ci/readme-commands never runs sfxeh {spelled}")


def test_every_flag_the_documentation_shows_is_exercised() -> None:
    shown = set(re.findall(r"`sfxeh [a-z]+[^`]*`", DOCUMENTATION))
    shown |= {c for c in _console_commands() if "sfxeh " in c}
    flags = {flag for command in shown for flag in re.findall(r"--[a-z][a-z-]*", command)}
    assert len(flags) > 20, "the documentation shows few flags: the patterns above are out of date"
    run = SCRIPT + "\n".join(_console_commands())
    for flag in flags:
        assert re.search(rf"{flag}\b", run), (
            f"the documentation shows {flag}, neither .ci/readme-commands nor a page's console "
            "block uses it")


def test_every_page_is_run_by_ci_or_replayed_by_the_tutorial_test() -> None:
    run = set(runpages.pages())
    tutorial = {p for p in PAGES if p.parent == DOCS / "tutorial"}
    assert run | tutorial == set(PAGES) and not run & tutorial
    assert "tutorial_pages()" in (REPO / "tests" / "unit" / "knowledge" / "test_tutorial.py").read_text()
    for page in PAGES:
        # read_steps refuses a sh/bash block (shell commands are console blocks, which CI runs)
        # and, on the tutorial's pages, a yaml/python/diff block without its marker
        required = ("yaml", "python", "diff") if page in tutorial else ()
        runpages.read_steps(page.read_text(encoding="utf-8"), page.name, required)


def test_a_page_skips_a_console_block_only_saying_what_runs_it_instead() -> None:
    for page in PAGES:
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("% ci: skip"):
                reason = line.removeprefix("% ci: skip, ")
                assert reason != line and re.search(r"(tests|benchmarks)/\S+\.py|results/", reason), (
                    f"{page.name}: {line!r} does not name what runs these commands instead")


def test_every_result_is_dated_with_its_commit() -> None:
    for page in (DOCS / "results").glob("*.md"):
        if page.name == "index.md":
            continue
        text = page.read_text(encoding="utf-8")
        assert re.search(r"\b20\d\d-\d\d-\d\d\b", text), f"{page.name} gives no date"
        assert re.search(r"\b[0-9a-f]{7,40}\b", text), f"{page.name} names no commit"


def test_the_documentation_names_commits_not_work_branches() -> None:
    for page in [REPO / "README.md", REPO / "knowledge" / "README.md", *PAGES]:
        text = page.read_text(encoding="utf-8")
        found = re.search(r"\b(branch h\d+|h\d+'s|merge of h\d+|other sessions)\b", text)
        assert not found, f"{page.name}: {found.group(0)!r}: name the commit (and the load)"


def test_the_readme_fits_one_screen_with_the_two_set_up_commands() -> None:
    lines = README.splitlines()
    assert len(lines) <= 60, f"README.md has {len(lines)} lines: the rest belongs in docs/"
    blocks = re.findall(r"```sh\n(.*?)```", README, re.S)
    assert len(blocks) == 2 and blocks[0].rstrip().endswith("sfxeh demo"), blocks
    assert "python -m pytest" in blocks[1]
    # CI's full environment is the README's test set-up
    extras = re.search(r"pip install (?:-c \S+ )?'\.\[([a-z,]+)\]'", blocks[1]).group(1)
    assert f'"$root[{extras}]"' in CI
    for part in ("tutorial", "howto", "reference", "explanation", "results"):
        assert f"docs/{part}/" in README and (DOCS / part / "index.md").is_file(), part


def test_ci_builds_the_docs_with_warnings_as_errors() -> None:
    assert re.search(r'pip install --quiet "\$root\[docs\]"', CI)
    assert re.search(r"-m sphinx -W\b", CI)
    assert re.search(r"docs_required=\(3\.1\d", CI)


def test_ci_runs_the_readme_commands_in_a_plain_install() -> None:
    """The plain environment installs the package without extras, and a required Python runs it."""
    assert re.search(r'pip install --quiet "\$root"(?!\[)', CI)
    assert re.search(r"plain_required=\(3\.1\d", CI)
    assert 'bash "$root/.ci/readme-commands"' in CI
    assert 'expect 0 "$python" "$root/docs/runpages.py"' in SCRIPT


def test_ci_never_uses_the_users_case_library() -> None:
    assert "export SFXEH_CASE_LIBRARY=\"$work/" in SCRIPT
    for line in SCRIPT.splitlines():
        if "-u SFXEH_CASE_LIBRARY" in line:
            assert 'XDG_DATA_HOME="$work/' in line and 'HOME="$work/' in line, line


def test_every_public_name_is_in_the_python_api_reference() -> None:
    import sfxeh

    page = (DOCS / "reference" / "python-api.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\.\. auto(?:class|function):: sfxeh\.(\w+)$", page, re.M))
    public = set(sfxeh.__all__) - {"__version__"}
    assert public <= documented, f"not in docs/reference/python-api.md: {sorted(public - documented)}"
