"""The docs hold together: their links and the repository paths they name exist, no tracked text
names numbered work sessions or issue numbers a reader cannot see, and the README's cheap
commands run as it writes them."""

from __future__ import annotations

import re
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: every Markdown file whose links must resolve
LINKED_DOCS = [README, *sorted((ROOT / "docs").rglob("*.md"))]
#: the files whose repository paths (in backticks, code blocks or links) must exist
PATH_DOCS = [README, *sorted((ROOT / "docs").glob("*.md"))]
PATH_CODE = sorted((ROOT / "bench").rglob("*.py"))
#: first folders of the repository's own paths; data/, reports/, outputs/ and multirun/ are made
#: by its commands, not kept in it
TRACKED = {"arms", "bench", "conf", "docs", "mjcf_templates", "structure_learning", "tests"}
#: the tracked files that may not name numbered sessions or issues
HISTORY_FREE = ["docs", "README.md", "conf", "structure_learning", "arms", "bench", "tests"]

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
INLINE_CODE = re.compile(r"`[^`\n]+`")
LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
LINK_TEXT = re.compile(r"!?\[([^\]\n]*)\]\(")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)
PATH = re.compile(r"(?<![\w./<>-])((?:[A-Za-z_][\w.-]*/)+[\w.-]*)")
#: `git show <rev>:<path>` and other <rev>:<path> citations name what git keeps, not the tree
REV_PATH = re.compile(r"\b[0-9a-f]{7,40}(?:[\^~]\d*)*:\S+")
#: a path a command writes (`--out FILE`, `out=FILE`, `> FILE`) need not exist yet
WRITTEN = re.compile(r"(?:--out[ =]|\bout=|--figure[ =]|--json[ =]|>\s*)$")
HISTORY = [
    re.compile(r"\bsessions?\s+\d+", re.I),
    re.compile(r"\bissues?\s+#?\d+", re.I),
]
#: in Markdown also a bare issue number such as "#12"
MD_ISSUE = re.compile(r"(?<![\w&#/])#\d+\b")


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _without_code(text: str) -> str:
    """The text with its fenced code blocks and inline code spans blanked (lines kept)."""
    text = FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    return INLINE_CODE.sub("", text)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*]|<[^>]+>", "", heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


@cache
def anchors(path: Path) -> frozenset[str]:
    seen: dict[str, int] = {}
    out = set()
    for heading in HEADING.findall(FENCE.sub("", path.read_text())):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return frozenset(out)


def _broken_links(doc: Path) -> list[str]:
    broken = []
    for lineno, line in enumerate(_without_code(doc.read_text()).splitlines(), 1):
        for target in LINK.findall(line):
            if re.match(r"[a-z][\w+.-]*:", target):  # https:, mailto: ...
                continue
            name, _, anchor = target.partition("#")
            dest = (doc.parent / name).resolve() if name else doc
            where = f"{_rel(doc)}:{lineno}: {target}"
            if not dest.exists():
                broken.append(f"{where} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                broken.append(f"{where} (no heading #{anchor} in {_rel(dest)})")
    return broken


@pytest.mark.parametrize("doc", LINKED_DOCS, ids=_rel)
def test_every_relative_link_resolves_to_a_file_and_heading(doc):
    assert not _broken_links(doc)


def _named_paths(path: Path) -> list[tuple[int, str]]:
    """(line, path) of each repository path a doc names in code or in a link's text (its
    target is the link test's), or a bench file names anywhere; less `<rev>:<path>` citations
    and the files a command writes."""
    text = path.read_text()
    if path.suffix == ".md":
        spans = [(m.start(), m.group(0)) for m in re.finditer(r"```.*?```|`[^`\n]+`", text, re.S)]
        spans += [(m.start(1), m.group(1)) for m in LINK_TEXT.finditer(text)]
    else:
        spans = [(0, text)]
    out = set()
    for start, chunk in spans:
        chunk = REV_PATH.sub(lambda m: " " * len(m.group(0)), chunk)
        first = text.count("\n", 0, start) + 1
        for m in PATH.finditer(chunk):
            name = m.group(1).rstrip(".,:;")
            if name.split("/")[0] in TRACKED and not WRITTEN.search(chunk[: m.start()]):
                out.add((first + chunk.count("\n", 0, m.start()), name))
    return sorted(out)


def _is_placeholder(name: str) -> bool:
    """conf/model/NAME.yaml, bench/NAME.py: a part in capitals stands for any name."""
    return any(part.split(".")[0].isupper() for part in name.split("/"))


@pytest.mark.parametrize("path", PATH_DOCS + PATH_CODE, ids=_rel)
def test_every_repository_path_named_exists(path):
    missing = [
        f"{_rel(path)}:{lineno}: {name}"
        for lineno, name in _named_paths(path)
        if not (ROOT / name).exists() and not _is_placeholder(name)
    ]
    assert not missing


def _tracked_texts():
    try:
        listed = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "-z", "--", *HISTORY_FREE],
            capture_output=True,
            check=True,
        ).stdout.decode()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for name in filter(None, listed.split("\0")):
        path = ROOT / name
        try:
            data = path.read_bytes()
        except OSError:  # listed but deleted in the working tree
            continue
        if b"\0" in data:
            continue
        try:
            yield path, data.decode()
        except UnicodeDecodeError:
            continue


def test_no_tracked_text_names_numbered_sessions_or_issues():
    """History belongs in dates and commit ids: "session N" or "issue N" names something the
    reader of the repository cannot see."""
    found = []
    for path, text in _tracked_texts():
        patterns = HISTORY + ([MD_ISSUE] if path.suffix == ".md" else [])
        for lineno, line in enumerate(text.splitlines(), 1):
            for pattern in patterns:
                for m in pattern.finditer(line):
                    found.append(f"{_rel(path)}:{lineno}: {m.group(0)!r} in {line.strip()[:90]}")
    assert not found, "\n".join(["numbered sessions or issues named:", *found])


#: the README's cheap commands, as it writes them
CHEAP = ["python train.py --help", "python -m arms --help", "structure-learning --help"]


def _readme_commands() -> list[str]:
    blocks = re.findall(r"^```(?:bash|sh)?\n(.*?)^```", README.read_text(), re.M | re.S)
    return [line.split("#")[0].strip() for block in blocks for line in block.splitlines()]


@pytest.mark.parametrize("command", CHEAP)
def test_a_cheap_readme_command_runs_as_written(command):
    assert command in _readme_commands(), f"the README no longer shows `{command}`"
    program, *args = command.split()
    if program == "python":
        argv = [sys.executable, *args]
    else:  # a console script of the package, beside the interpreter
        script = Path(sys.executable).with_name(program)
        assert script.exists(), f"{script} is missing: run `make install`"
        argv = [str(script), *args]
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
