"""The HTML side of the reports: a self-contained ``index.html`` per report, and the top-level index.

The last test opens the page in a real browser (headless chromium) and checks that something was
drawn; it is skipped when chromium is not installed (``.ci/run`` installs Debian's package).
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench.reporting import Report, markdown_table, write_index  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TITLE = "A small <test> report"


class _Collector(HTMLParser):
    """Records the tags, their attributes and the text of a page; checks that tags balance."""

    VOID = {"meta", "img", "hr", "br", "link", "input"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.stack: list[str] = []
        self.text: list[str] = []
        self.title = ""
        self._in_title = False

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag not in self.VOID:
            self.stack.append(tag)
        self._in_title = tag == "title"

    def handle_startendtag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_endtag(self, tag):
        if tag in self.VOID:
            return
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}> (open: {self.stack})"
        self.stack.pop()
        self._in_title = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_title:
            self.title += data


def _parse(page: Path) -> _Collector:
    p = _Collector()
    p.feed(page.read_text(encoding="utf-8"))
    p.close()
    assert not p.stack, f"unclosed tags: {p.stack}"
    return p


def _build(out_root: Path) -> Path:
    """Write a small report (a table, a figure, numbers) into ``out_root/demo``; returns the directory."""
    rep = Report("demo", title=TITLE, out_root=out_root)
    table = markdown_table(["gain", "rate", "note"], [[0.5, 0.123456, "a|b"], [1.0, 2.5e-7, "plain"]])
    rep.section("Numbers", "The table:\n\n" + table)
    fig, ax = plt.subplots(figsize=(4, 3))
    t = np.linspace(0, 1, 50)
    ax.plot(t, np.sin(2 * np.pi * t), color="tab:red", linewidth=3)
    ax.set_title("a sine")
    rep.figure("sine", fig, caption="One period of a sine")
    rep.numbers["rate"] = 0.123456
    rep.numbers["series"] = np.arange(3)
    return rep.write()


@pytest.fixture
def built(tmp_path: Path) -> Path:
    """The small report, written into ``tmp_path/out/demo``."""
    return _build(tmp_path / "out")


def test_report_writes_a_self_contained_index_html(built: Path):
    for name in ("report.md", "index.html", "numbers.json", "timings.json", "sine.png"):
        assert (built / name).is_file(), name
    numbers = json.loads((built / "numbers.json").read_text())
    assert numbers["rate"] == 0.123456 and numbers["series"] == [0, 1, 2] and "versions" in numbers

    page = built / "index.html"
    parsed = _parse(page)
    tags = [t for t, _ in parsed.tags]
    assert parsed.title == TITLE
    assert "h1" in tags and "h2" in tags and "style" in tags
    # no script can run in the page: a Content-Security-Policy that allows none, images only as data URIs
    csp = [a for t, a in parsed.tags if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"]
    assert len(csp) == 1 and "script-src 'none'" in (csp[0]["content"] or "") and "script" not in tags
    assert "img-src data:" in (csp[0]["content"] or "")

    # the markdown table became an HTML table with the header and the formatted cells
    html_text = page.read_text(encoding="utf-8")
    tables = re.findall(r"<table>.*?</table>", html_text, flags=re.S)
    assert len(tables) == 1
    assert all(f"<th>{h}</th>" in tables[0] for h in ("gain", "rate", "note"))
    assert "<td>0.1235</td>" in tables[0] and "<td>2.5e-07</td>" in tables[0] and "<td>a|b</td>" in tables[0]
    assert tags.count("tr") == 3

    # the figure is embedded: a data URI whose bytes are exactly the PNG written beside the page
    imgs = [a for t, a in parsed.tags if t == "img"]
    assert len(imgs) == 1
    src = imgs[0]["src"] or ""
    prefix = "data:image/png;base64,"
    assert src.startswith(prefix)
    data = base64.b64decode(src[len(prefix):], validate=True)
    assert data.startswith(PNG_MAGIC)
    assert data == (built / "sine.png").read_bytes()
    assert imgs[0]["alt"] == "One period of a sine"
    assert "sine.png" not in html_text  # nothing refers to a file outside the page

    # the versions footer of report.md is there too
    footer = [line for line in (built / "report.md").read_text().splitlines() if line.startswith("Versions: ")]
    assert len(footer) == 1
    assert "footer" in tags
    assert footer[0] in "".join(parsed.text)


def test_report_html_is_deterministic(built: Path, tmp_path: Path):
    """Writing the same report twice gives the same page (reports carry no time stamps)."""
    again = _build(tmp_path / "again")
    assert (again / "index.html").read_bytes() == (built / "index.html").read_bytes()


def test_write_index_links_every_report(built: Path):
    out_root = built.parent
    (out_root / "not_a_report").mkdir()  # a directory without a report is not listed
    other = Report("second", title="Second report", out_root=out_root)
    other.section("Only", "text")
    other.write()

    index = write_index(out_root)
    assert index == out_root / "index.html"
    parsed = _parse(index)
    hrefs = [a["href"] for t, a in parsed.tags if t == "a"]
    assert hrefs == ["demo/index.html", "demo/numbers.json", "second/index.html", "second/numbers.json"]
    for href in hrefs:  # every link resolves to a file relative to the index page
        assert (index.parent / href).is_file(), href
    text = "".join(parsed.text)
    assert TITLE in text and "Second report" in text  # the titles (first "# " line of report.md)
    assert "not_a_report" not in text
    assert re.search(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d", text)  # when each was written


def test_write_index_of_an_empty_root(tmp_path: Path):
    index = write_index(tmp_path / "nothing")
    assert index.is_file()
    assert "No reports" in index.read_text()


def test_report_renders_in_a_real_browser(built: Path, tmp_path: Path):
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("chromium is not installed (Debian package chromium; .ci/run installs it)")
    shot = tmp_path / "shot.png"
    cmd = [
        chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", "--window-size=1000,800",
        (built / "index.html").resolve().as_uri(),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert shot.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"
    img = mpimg.imread(shot)
    assert img.shape[:2] == (800, 1000)
    rgb = img[..., :3]
    colours = np.unique(rgb.reshape(-1, 3), axis=0)
    assert rgb.std() > 0.02, "the screenshot is blank"
    assert len(colours) > 10, "the screenshot is blank"
    # the red line of the embedded figure was drawn, so the data URI image loaded
    red = (rgb[..., 0] > 0.7) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35)
    assert red.sum() > 50, "the embedded figure was not drawn"


def test_browser_check_skips_without_chromium(built: Path, tmp_path: Path, monkeypatch):
    """Without chromium on PATH the browser test skips rather than fails."""
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    with pytest.raises(pytest.skip.Exception, match="chromium is not installed"):
        test_report_renders_in_a_real_browser(built, tmp_path)


def test_lists_directly_after_text_or_a_table_render_as_lists(tmp_path: Path):
    """GitHub starts a list right after a paragraph or a table line; the HTML page does too."""
    rep = Report("lists", title="Lists", out_root=tmp_path)
    rep.section("After text", "Assumptions:\n- first,\n  continued\n- second\n\nA paragraph after the list.")
    rep.section("After a table", markdown_table(["a", "b"], [[1, 2]]) + "\n- a note under the table")
    page = (rep.write() / "index.html").read_text()
    assert page.count("<ul>") == 2 and page.count("<li>") == 3
    assert re.search(r"<li>first,\s+continued</li>", page)
    assert "<p>A paragraph after the list.</p>" in page
    assert "<td>- a note" not in page and "<li>a note under the table</li>" in page
