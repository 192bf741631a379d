"""The report writer trusts nothing from a file, and never leaves a half-written or mixed report.

Issue 13, sections 1 and 2: hostile names and strings (checked on the written tree and the parsed HTML),
the one path resolver, a report process killed (SIGTERM, SIGKILL) in the middle of writing, two
processes writing the same report at once, and two builds that must be byte-identical.
"""

from __future__ import annotations

import base64
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from html.parser import HTMLParser
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from workbench.exceptions import ArgumentError, UnsafePathError  # noqa: E402
from workbench.reporting import (  # noqa: E402
    CSP,
    RESERVED_NAMES,
    Report,
    escape_md,
    markdown_table,
    md_code,
    resolve_output,
    slug,
    write_atomic,
    write_index,
)

SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")

HOSTILE_NAMES = [
    "../../etc/passwd", "/etc/passwd", "..", ".", "", "   ", "a/b", "a\\b", "C:\\Windows\\x", "index.html",
    "INDEX.HTML", "numbers.json", "report.md", "timings.json", "sweeps", "con", "NUL", "com1", "lpt9.txt",
    ".hidden", "-rf", "__", "<script>alert(1)</script>", "![x](/etc/passwd)", "name\x00with\x00nul",
    "line\nbreak", "tab\there", "\u202eevil", "é", "日本語", "a" * 300, "x" * 79 + "/" + "y" * 79,
    "$(rm -rf ~)", "`id`", "%2e%2e%2f", "file:///etc/passwd", "a..b", "~root",
]


class _Page(HTMLParser):
    """Tags with attributes and the text of a page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    handle_startendtag = handle_starttag

    def handle_data(self, data):
        self.text.append(data)


def _page(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def _assert_safe_page(path: Path, *, images: int) -> _Page:
    """No script anywhere, the CSP meta, only embedded PNG images, no dangerous link."""
    p = _page(path)
    tags = [t for t, _ in p.tags]
    for bad in ("script", "iframe", "object", "embed", "base", "form", "link"):
        assert bad not in tags, (bad, path)
    for _, attrs in p.tags:
        assert not any(k.startswith("on") for k in attrs), attrs  # no event handler attribute
    csp = [a for t, a in p.tags if t == "meta" and (a.get("http-equiv") or "").lower() == "content-security-policy"]
    assert len(csp) == 1 and csp[0]["content"] == CSP
    assert "script-src 'none'" in CSP and "default-src 'none'" in CSP and "img-src data:" in CSP
    srcs = [a.get("src") or "" for t, a in p.tags if t == "img"]
    assert len(srcs) == images
    assert all(s.startswith("data:image/png;base64,") for s in srcs), srcs
    for t, a in p.tags:
        if t == "a" and "href" in a:
            assert not re.match(r"\s*(javascript|data|file|vbscript):", a["href"] or "", re.I), a
    return p


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


# ---------------------------------------------------------------------------- slugs and the resolver
@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_slug_of_a_hostile_name_is_a_plain_name_inside_the_root(name: str, tmp_path: Path):
    s = slug(name)
    assert SLUG.fullmatch(s), s
    assert len(s) <= 80 and s.lower() not in RESERVED_NAMES and s.lower().split(".")[0] not in RESERVED_NAMES
    path = resolve_output(tmp_path, s)
    assert path.parent == tmp_path and path.name == s


def test_slug_keeps_plain_names_and_separates_long_ones():
    for plain in ("kim_bien", "suzuki_stability", "errors_T0p002", "two-mass"):
        assert slug(plain) == plain
    assert slug("a" * 300) != slug("a" * 299 + "b")  # cut names keep a hash of the whole name
    assert slug("index") == "index_" and slug("") == "item" and slug("", default="report") == "report"


@pytest.mark.parametrize("part", [
    "/etc", "..", ".", "", "a/b", "../x", "a\\b", "index.html", "INDEX.HTML", "numbers.json", "Report.md",
    "timings.json", "sweeps", "con", "nul.txt", ".hidden", "-x", "a..b", "a b", "é",
])
def test_resolver_refuses_every_name_that_is_not_plain(part: str, tmp_path: Path):
    with pytest.raises(UnsafePathError, match=re.escape(repr(part))) as info:
        resolve_output(tmp_path, part, owner="test")
    assert isinstance(info.value, ArgumentError) and str(info.value).startswith("test: ")
    assert list(tmp_path.iterdir()) == []  # nothing was created


def test_resolver_refuses_a_link_and_a_file_as_root(tmp_path: Path):
    outside = tmp_path / "outside"
    outside.mkdir()
    root = tmp_path / "out"
    root.mkdir()
    (root / "evil").symlink_to(outside, target_is_directory=True)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        resolve_output(root, "evil")
    rep = Report("evil", title="t", out_root=root)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        rep.write()
    assert list(outside.iterdir()) == []  # nothing followed the link
    assert sorted(p.name for p in root.iterdir()) == ["evil"]  # and no staging folder is left
    (tmp_path / "file").write_text("x")
    with pytest.raises(UnsafePathError, match="not a folder"):
        resolve_output(tmp_path / "file", "a")
    assert resolve_output(root, "index.html", reserved_ok=True) == root / "index.html"


# ---------------------------------------------------------------------------- escaping
@pytest.mark.parametrize("text", [
    "<script>alert(1)</script>", "![x](/etc/passwd)", "[a](javascript:alert(1))", "**bold** _it_ `code`",
    "a|b", "# heading", "- item", "1. item", "> quote", "&amp; &lt;", "line\nbreak <b>", "\\*", "~~del~~",
])
def test_escaped_text_renders_as_itself(text: str, tmp_path: Path):
    """escape_md and md_code in a paragraph and in a table cell: the HTML's text is the string (line
    breaks as spaces), and the page holds no element the string could have made."""
    rep = Report("esc", title=text, out_root=tmp_path)
    rep.section(text, "Text: " + escape_md(text) + "\n\nCode: " + md_code(text) + "\n\n"
                + markdown_table(["h" + text], [[text]]))
    d = rep.write()
    p = _assert_safe_page(d / "index.html", images=0)
    shown = text.replace("\n", " ")
    body = "".join(p.text)
    assert body.count(shown) >= 5, body  # the title, the heading, the text, the code span, the cell (+ header)
    tags = [t for t, _ in p.tags]
    for made in ("b", "strong", "em", "del", "blockquote", "ul", "ol", "a", "img"):
        assert made not in tags, made
    md = "\n".join(line for line in (d / "report.md").read_text().splitlines() if not line.startswith("Code: "))
    assert "<script" not in md and "](/etc/passwd)" not in md  # outside code spans, markup is escaped


def test_a_hostile_report_stays_in_its_folder_and_its_page_stays_inert(tmp_path: Path):
    """A name that climbs, a title with script, hostile cells and captions, and raw Markdown that was not
    escaped (HTML, images of local and remote files, a javascript: link): the tree holds only the report,
    the page only the report's own figure."""
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"\x89PNG\r\n\x1a\nSECRET-OUTSIDE")
    root = tmp_path / "out"
    root.mkdir()
    (root / "planted.png").write_bytes(b"\x89PNG\r\n\x1a\nSECRET-ROOT")
    rep = Report("../../etc/passwd", title="<script>alert('title')</script>", out_root=root)
    raw = ("raw: <script>alert(4)</script> <img src=x onerror=alert(5)> ![a](/etc/passwd) ![b](../secret.png)"
           " ![c](../planted.png) ![d](http://evil.example/x.png) ![e](file:///etc/passwd) [f](javascript:alert(6))"
           " [g](JaVaScRiPt:alert(7)) [h](data:text/html;base64,PHNjcmlwdD4=)\n\n<iframe src=\"x\"></iframe>")
    rep.section("<img src=x onerror=alert(1)>", raw + "\n\n" + markdown_table(
        ["<b>h</b>", "![x](/etc/passwd)"], [["<script>alert(2)</script>", "[l](javascript:alert(3))"]]))
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    rep.figure("../../evil", fig, caption="![cap](/etc/passwd) <script>x</script>")
    d = rep.write()
    assert d == root / "etc_passwd"
    assert _tree(tmp_path) == {"secret.png", "out", "out/planted.png", "out/etc_passwd", "out/.etc_passwd.lock",
                               *(f"out/etc_passwd/{f}" for f in
                                 ("evil.png", "report.md", "index.html", "numbers.json", "timings.json"))}
    html_text = (d / "index.html").read_text()
    p = _assert_safe_page(d / "index.html", images=1)
    img = next(a for t, a in p.tags if t == "img")
    assert base64.b64decode((img["src"] or "").split(",", 1)[1]) == (d / "evil.png").read_bytes()
    assert "SECRET" not in html_text and base64.b64encode(b"SECRET").decode()[:6] not in html_text
    body = "".join(p.text)
    for shown in ("<script>alert(4)</script>", "<script>alert(2)</script>", "<img src=x onerror=alert(1)>",
                  "<script>alert('title')</script>", "![x](/etc/passwd)", "[l](javascript:alert(3))",
                  "[image not embedded: a (/etc/passwd)]", "[image not embedded: d (http://evil.example/x.png)]"):
        assert shown in body, shown
    assert [a for t, a in p.tags if t == "a"] == [{}, {}, {}]  # f, g, h kept their text, lost their target
    write_index(root)
    _assert_safe_page(root / "index.html", images=0)


def test_write_index_lists_only_plain_report_folders(tmp_path: Path):
    root = tmp_path / "out"
    Report("good", title="<i>Good</i>", out_root=root).write()
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "report.md").write_text("# Linked\n")
    (root / "linked").symlink_to(outside, target_is_directory=True)
    (root / ".good.partial-1-x").mkdir()
    (root / ".good.partial-1-x" / "report.md").write_text("# Partial\n")
    page = _assert_safe_page(write_index(root), images=0)
    hrefs = [a["href"] for t, a in page.tags if t == "a"]
    assert hrefs == ["good/index.html", "good/numbers.json"]
    assert "<i>Good</i>" in "".join(page.text)


def test_write_atomic_replaces_whole_and_leaves_no_temporary(tmp_path: Path):
    target = tmp_path / "f.txt"
    write_atomic(target, "old")
    write_atomic(target, b"new")
    assert target.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == ["f.txt"]
    assert target.stat().st_mode & 0o777 == 0o644


# ---------------------------------------------------------------------------- interrupted and concurrent writes
_WRITER = textwrap.dedent("""
    import sys
    from workbench.reporting import Report
    root, tag, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    i = 0
    while count < 0 or i < count:
        rep = Report("r", title=f"build {tag}-{i}", out_root=root)
        rep.section("Which", f"build {tag}-{i}")
        rep.numbers["build"] = f"{tag}-{i}"
        rep.numbers["bulk"] = list(range(60000))   # a write that takes a while
        rep.write()
        print(f"wrote {tag}-{i}", flush=True)
        i += 1
""")


def _writer(tmp_path: Path, root: Path, tag: str, count: int) -> subprocess.Popen:
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    return subprocess.Popen([sys.executable, str(script), str(root), tag, str(count)], stdout=subprocess.PIPE,
                            text=True)


def _assert_whole(d: Path) -> str:
    """The report in ``d`` is complete and from one build; returns that build's tag.

    The files are read through one descriptor of the folder, as a reader that opened the report once
    sees it: a swap during the reading cannot mix two builds here (the folder read may be removed, which
    raises ``FileNotFoundError``)."""
    fd = os.open(d, os.O_RDONLY | os.O_DIRECTORY)
    try:
        def read(name: str) -> str:
            with open(os.open(name, os.O_RDONLY, dir_fd=fd), encoding="utf-8") as fh:
                return fh.read()

        assert sorted(os.listdir(fd)) == ["index.html", "numbers.json", "report.md", "timings.json"]
        numbers = json.loads(read("numbers.json"))
        md, html_text = read("report.md"), read("index.html")
    finally:
        os.close(fd)
    tag = numbers["build"]
    assert numbers["bulk"] == list(range(60000))
    assert md.startswith(f"# build {escape_md(tag)}\n") and md.endswith("\n") and "Versions: " in md
    assert f"<title>build {tag}</title>" in html_text and html_text.endswith("</html>\n")
    return tag


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_report_killed_mid_write_leaves_the_previous_one_intact(sig: int, tmp_path: Path):
    root = tmp_path / "out"
    first = _writer(tmp_path, root, "old", 1)
    assert first.wait(timeout=120) == 0
    assert _assert_whole(root / "r") == "old-0"
    seen = {"old-0"}
    for delay in (0.0, 0.05, 0.13, 0.29):
        proc = _writer(tmp_path, root, f"k{delay}", -1)
        assert (proc.stdout.readline() if proc.stdout else "").startswith("wrote ")  # it is writing in a loop
        time.sleep(delay)
        proc.send_signal(sig)
        proc.wait(timeout=60)
        assert proc.returncode == -sig
        seen.add(_assert_whole(root / "r"))
    assert len(seen) > 1  # the killed runs did replace the report, each time whole
    done = _writer(tmp_path, root, "last", 1)
    assert done.wait(timeout=120) == 0
    assert _assert_whole(root / "r") == "last-0"
    # the staging folders of the killed runs are gone, and nothing but the report and its lock remains
    assert sorted(p.name for p in root.iterdir()) == [".r.lock", "r"]


def test_two_concurrent_builds_never_mix(tmp_path: Path):
    root = tmp_path / "out"
    procs = [_writer(tmp_path, root, tag, 4) for tag in ("A", "B")]
    deadline = time.monotonic() + 120
    checks = 0
    while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
        if (root / "r").is_dir():
            try:
                _assert_whole(root / "r")
                checks += 1
            except FileNotFoundError:  # the folder it opened was swapped out and removed while reading
                pass
        time.sleep(0.01)
    assert [p.wait(timeout=60) for p in procs] == [0, 0]
    assert _assert_whole(root / "r") in {"A-3", "B-3"}
    assert sorted(p.name for p in root.iterdir()) == [".r.lock", "r"]
    assert checks > 0


# ---------------------------------------------------------------------------- reproducible
def test_two_builds_are_byte_identical_and_timings_are_apart(tmp_path: Path):
    def build(root: Path, seconds: float) -> Path:
        rep = Report("same", title="Same <build>", out_root=root)
        rep.section("Numbers", markdown_table(["k", "x"], [["a", 0.1], ["b", 2.0 / 3.0]]))
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot([0, 1, 2], [1, 0, 1])
        rep.figure("curve", fig, caption="a curve")
        rep.numbers["x"] = [0.1, 2.0 / 3.0]
        rep.timings["design"] = seconds
        return rep.write()

    a, b = build(tmp_path / "a", 0.125), build(tmp_path / "b", 7.5)
    for name in ("report.md", "numbers.json", "index.html", "curve.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert json.loads((a / "timings.json").read_text()) == {"design": 0.125}
    assert json.loads((b / "timings.json").read_text()) == {"design": 7.5}
    assert "0.125" not in (a / "report.md").read_text() + (a / "numbers.json").read_text()
    assert not re.search(r"20\d\d-\d\d-\d\d", (a / "report.md").read_text() + (a / "numbers.json").read_text())
    os.utime(a / "report.md", (0, 0))  # only the top-level index shows when a report was written
