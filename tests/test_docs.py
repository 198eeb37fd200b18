"""Every fenced code block of README.md and docs/*.md is run, and prints what the page shows.

The convention is written down in docs/README.md ("Code blocks"); in short:

* ```python: run (a fresh namespace, in an empty folder); what it prints is compared with the
  ```text block that follows it, or must be empty when none follows;
* ```console: each ``$ COMMAND`` line (``\\`` continues it) is run in an empty folder (a plain
  ``udom ...`` by its entry point in this process, anything else by bash;
  ``UDOM_DOCS_SUBPROCESS=1``: everything by bash), and its stdout is compared with the lines
  under it; a last line ``[exit N]`` expects that status, any other non-zero status fails;
* a block after ``<!-- file: PATH -->`` must be the repository's file PATH, byte for byte;
* a ```text block after ``<!-- synopsis -->``: every ``udom CMD`` line names exactly the
  options that ``udom CMD --help`` lists;
* a block after ``<!-- not run: REASON -->`` is not run, and REASON may not be empty;
* any other block fails.

Compared output: trailing spaces and trailing blank lines are ignored; ``...`` inside a line
matches any text of that line (timings), a line of only ``...`` any number of lines.
"""
import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})\s*([^`\s]*)[^`]*$")
MARKER = re.compile(r"^<!--\s*(not run|file|synopsis)\s*(?::(.*?))?\s*-->\s*$")
RUNNABLE = {"python", "console"}


class Block:
    def __init__(self, page, index, lang, lines, line, marker):
        self.page, self.index, self.lang, self.line = page, index, lang, line
        self.text = "".join(lines)
        self.marker = marker            # (kind, argument) or None
        self.output = None              # the ```text block after a python block

    def where(self):
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def parse(page: Path) -> list:
    """The fenced blocks of a page, in order (a python block's output attached to it)."""
    lines = page.read_text().splitlines(keepends=True)
    blocks, i, prev = [], 0, None       # prev: the last non-blank line outside blocks
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            if lines[i].strip():
                prev = lines[i].strip()
            i += 1
            continue
        fence, lang, start = m.group(1), m.group(2).lower(), i + 1
        j = start
        while j < len(lines) and not (lines[j].strip().startswith(fence[0] * len(fence))
                                      and set(lines[j].strip()) == {fence[0]}):
            j += 1
        if j == len(lines):
            raise AssertionError(f"{page.name}:{i + 1}: a code block is not closed")
        mk = MARKER.match(prev or "")
        marker = (mk.group(1), (mk.group(2) or "").strip()) if mk else None
        blocks.append(Block(page, len(blocks), lang, lines[start:j], i + 1, marker))
        prev, i = None, j + 1
    # a ```text block right after a python block (blank lines between) is its output
    out = []
    for b in blocks:
        last = out[-1] if out else None
        if (b.lang == "text" and b.marker is None and last is not None
                and last.lang == "python" and last.output is None and last.marker is None
                and _only_blank_between(page, last, b)):
            last.output = b
            continue
        out.append(b)
    return out


def _only_blank_between(page, a, b):
    lines = page.read_text().splitlines()
    end_a = a.line + a.text.count("\n")     # the closing fence of a, 0-based
    return all(not s.strip() for s in lines[end_a + 1:b.line - 1])


BLOCKS = [b for page in PAGES for b in parse(page)]


def _pattern(expected: str):
    """A regex for expected output: '...' in a line is any text, a '...' line any lines."""
    parts = []
    for line in expected[:-1].split("\n"):         # expected ends with one newline
        if line.strip() == "...":
            parts.append("(?:[^\n]*\n)*?")
            continue
        parts.append(".*?".join(re.escape(p) for p in line.split("...")).replace(
            ".*?", "[^\n]*?") + "\n")
    return re.compile("".join(parts), re.S)


def _clean(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.rstrip().split("\n")) + "\n"


def check_output(got: str, expected: str, where: str):
    got, expected = _clean(got), _clean(expected)
    if "..." in expected:
        ok = _pattern(expected).fullmatch(got) is not None
    else:
        ok = got == expected
    assert ok, f"{where}: the output differs from the page\n--- page\n{expected}--- got\n{got}"


def _workdir(tmp_path: Path) -> Path:
    # an empty folder, with the repository's tests/ at hand for its data files
    (tmp_path / "tests").symlink_to(ROOT / "tests")
    return tmp_path


def _commands(block):
    """(command, expected stdout, expected status) of each '$ ' line of a console block."""
    out, cmd, expect = [], None, []
    lines = block.text.rstrip("\n").split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            if cmd is not None:
                out.append((cmd, expect))
            cmd, expect = line[2:], []
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd + "\n" + lines[i]
        else:
            assert cmd is not None, f"{block.where()}: output before the first '$ ' command"
            expect.append(line)
        i += 1
    if cmd is not None:
        out.append((cmd, expect))
    result = []
    for cmd, expect in out:
        status = 0
        if expect and re.fullmatch(r"\[exit \d+\]", expect[-1].strip()):
            status = int(expect.pop()[6:-1])
        result.append((cmd, "\n".join(expect), status))
    return result


def _plain_words(cmd: str):
    """The words of a command without pipes, redirections or substitutions, else None."""
    if "$" in cmd or "`" in cmd or "\n" in cmd:
        return None
    lex = shlex.shlex(cmd, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    words = list(lex)
    if any(w and set(w) <= set("();<>|&") for w in words):
        return None
    return shlex.split(cmd)


def _udom_in_process(argv):
    """(status, stdout, stderr) of ``udom ARGV`` run by its entry point in this process."""
    from octree.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as e:
            status = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return status or 0, out.getvalue(), err.getvalue()


def run_console(block, tmp_path, monkeypatch):
    env = dict(os.environ, MPLBACKEND="Agg", COLUMNS="100")
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    work = _workdir(tmp_path)
    monkeypatch.chdir(work)
    commands = _commands(block)
    assert commands, f"{block.where()}: a console block without a '$ ' command"
    for cmd, expected, status in commands:
        words = _plain_words(cmd)
        if words and words[0] == "udom" and not os.environ.get("UDOM_DOCS_SUBPROCESS"):
            # the entry point itself, in this process: the kernels load once for all blocks
            code, out, err = _udom_in_process(words[1:])
        else:
            r = subprocess.run(["bash", "-c", "set -o pipefail\n" + cmd], cwd=work, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               timeout=600)
            code, out, err = r.returncode, r.stdout, r.stderr
        assert code == status, (f"{block.where()}: `{cmd}` exited {code}, the page says "
                                f"{status}\n{err[-3000:]}")
        check_output(out, expected, f"{block.where()}: `{cmd}`")


def run_python(block, tmp_path, monkeypatch):
    monkeypatch.chdir(_workdir(tmp_path))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(block.text, block.where(), "exec"), {"__name__": "__docs__"})
    expected = block.output.text if block.output is not None else ""
    check_output(buf.getvalue(), expected, block.where())


def _help_options(command: str) -> set:
    code, out, err = _udom_in_process([command, "--help"])
    assert code == 0, err
    usage = out.split("\n\n")[0]                # the usage paragraph lists every option
    return set(re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", usage)) - {"-h", "--help"}


def check_synopsis(block):
    entries = []
    for line in block.text.split("\n"):
        code = line.split("#")[0].rstrip()
        if code.startswith("udom "):
            entries.append(code)
        elif code.startswith(" ") and entries:
            entries[-1] += " " + code.strip()
    assert entries, f"{block.where()}: a synopsis without a 'udom COMMAND' line"
    shown = {}
    for e in entries:
        words = e.split()
        if words[1].startswith("-"):
            continue                                # udom --version
        shown.setdefault(words[1], set()).update(re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)",
                                                            " ".join(words[2:])))
    for command, options in shown.items():
        have = _help_options(command)
        assert options - have == set(), (f"{block.where()}: udom {command} does not take "
                                         f"{sorted(options - have)}")
        assert have - options == set(), (f"{block.where()}: udom {command} also takes "
                                          f"{sorted(have - options)}, not in the synopsis")


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: f"{b.page.name}-{b.index}")
def test_block(block, tmp_path, monkeypatch):
    if block.marker is not None:
        kind, arg = block.marker
        if kind == "not run":
            assert arg, f"{block.where()}: '<!-- not run: REASON -->' needs a reason"
            return
        if kind == "file":
            path = ROOT / arg
            assert arg and path.is_file(), f"{block.where()}: no file {arg!r}"
            assert block.text == path.read_text(), f"{block.where()}: differs from {arg}"
            return
        if kind == "synopsis":
            check_synopsis(block)
            return
    if block.lang == "python":
        run_python(block, tmp_path, monkeypatch)
    elif block.lang == "console":
        run_console(block, tmp_path, monkeypatch)
    else:
        pytest.fail(f"{block.where()}: a ```{block.lang or '(no language)'} block that is not "
                    "run: make it python or console, or mark it (docs/README.md, 'Code blocks')")


def test_pages_and_blocks_are_found():
    names = {p.name for p in PAGES}
    assert {"README.md", "cli.md", "mechanisms.md", "python.md", "results.md"} <= names
    readme = [b for b in BLOCKS if b.page.name == "README.md"]
    # the two commands of the first screen, byte for byte (CI runs the second)
    assert readme[0].text == ('python3 -m venv .venv && . .venv/bin/activate && pip install '
                              '".[test]" && udom map workspace --slice y=0.5 --depth 10 '
                              '--plot slice.png -o slice.npz\n')
    assert readme[1].text == "python -m pytest -q\n"
    assert "python -m pytest -q" in (ROOT / ".ci" / "run").read_text()
    assert sum(b.lang in RUNNABLE and b.marker is None for b in BLOCKS) >= 10


def test_the_checks_fail_when_they_should(tmp_path):
    with pytest.raises(AssertionError):
        check_output("in 0.31 s\nleaves 12\n", "in ... s\nleaves 13\n", "t")
    check_output("in 0.31 s\nleaves 12\n", "in ... s\nleaves 12", "t")
    check_output("a\nb\nc\nd\n", "a\n...\nd\n", "t")
    with pytest.raises(AssertionError):
        check_output("a\nb\n", "a\n", "t")
    page = tmp_path / "p.md"
    page.write_text("x\n\n```python\nprint(1)\n```\n\n```text\n1\n```\n\n"
                    "<!-- not run: why -->\n```bash\nrm -rf /\n```\n\n```\nplain\n```\n")
    blocks = parse(page)
    assert [b.lang for b in blocks] == ["python", "bash", ""]
    assert blocks[0].output.text == "1\n" and blocks[1].marker == ("not run", "why")
    assert blocks[2].marker is None


def test_links_resolve():
    # every relative link and picture of the pages points at a file of the repository
    link = re.compile(r"\]\(([^)\s]+)\)")
    for page in PAGES:
        for target in link.findall(page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            assert path.exists(), f"{page.relative_to(ROOT)}: broken link {target}"


def test_no_indented_code_blocks():
    # an indented code block would escape the tests: every code block is fenced
    markdown_it = pytest.importorskip("markdown_it")
    md = markdown_it.MarkdownIt("commonmark")
    for page in PAGES:
        tokens = md.parse(page.read_text())
        assert not [t for t in tokens if t.type == "code_block"], page.name
        fences = [t for t in tokens if t.type == "fence"]
        assert len(fences) == sum(1 + (b.output is not None) for b in parse(page)), page.name
