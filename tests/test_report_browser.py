"""The demo's report in a real browser: headless Chromium renders it at a desktop width (1400 px)
and a phone width (390 px, the report in an iframe of that width: Chromium's headless window is
at least 500 px wide). A probe page reads the rendered document: every image decoded, the
summary and the IRI tables present, the summary on the first screen before the figures, no
horizontal overflow on the phone. `.ci/run` installs Debian's chromium; elsewhere the test skips
without it (never under CI=true)."""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess

import pytest

from modelgen.cli import main

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
PROBE = """<!DOCTYPE html><html><body style="margin:0">
<iframe id="f" src="report.html" style="width:%(width)dpx;height:%(height)dpx;border:0"></iframe>
<script>
document.getElementById("f").addEventListener("load", function () {
  var d = this.contentDocument, w = this.contentWindow;
  var top = function (el) { return el ? el.getBoundingClientRect().top : null; };
  var out = {
    scrollWidth: d.documentElement.scrollWidth, innerWidth: w.innerWidth,
    images: Array.prototype.map.call(d.images, function (i) {
      return {alt: i.alt, decoded: i.complete && i.naturalWidth > 0, width: i.naturalWidth}; }),
    summary: d.getElementById("summary") ? d.getElementById("summary").innerText : "",
    leadBottom: Math.max.apply(null, Array.prototype.map.call(
      d.querySelectorAll("#summary .lead"), function (p) {
        return p.getBoundingClientRect().bottom; })),
    firstFigureTop: top(d.querySelector("figure")),
    iriTables: Array.prototype.map.call(d.querySelectorAll("table.iri"), function (t) {
      return t.rows.length; }),
    overflowing: Array.prototype.filter.call(d.querySelectorAll("body *"), function (el) {
      return el.getBoundingClientRect().right > w.innerWidth + 0.5
        && !el.closest(".scroll"); }).map(function (el) { return el.tagName; })
  };
  var pre = document.createElement("pre"); pre.id = "probe";
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script></body></html>
"""


def _browser() -> str:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    if os.environ.get("CI") == "true":
        pytest.fail("no Chromium on the CI machine: .ci/run installs Debian's chromium")
    pytest.skip("no Chromium (apt install chromium) to render the report")


def _chromium(browser: str, *args: str) -> str:
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--allow-file-access-from-files", "--virtual-time-budget=20000", *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    browser = _browser()
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out)]) == 0
    return browser, out


def _probe(demo, width: int, height: int) -> dict:
    browser, out = demo
    page = out / f"probe-{width}.html"
    page.write_text(PROBE % {"width": width, "height": height}, encoding="utf-8")
    dom = _chromium(browser, f"--window-size={max(width, 500) + 40},{height + 40}",
                    "--dump-dom", page.as_uri())
    found = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert found, f"the probe did not run: {dom[-500:]}"
    import html

    return json.loads(html.unescape(found.group(1)))


def test_desktop_first_screen_answers_both_questions(demo):
    seen = _probe(demo, 1400, 1400)
    assert seen["innerWidth"] == 1400
    figures = {"iri.png", "profile.png", "psd.png", "errors.png", "states.png", "loads.png"}
    assert {i["alt"] for i in seen["images"]} == figures
    assert all(i["decoded"] and i["width"] >= 800 for i in seen["images"]), seen["images"]
    summary = seen["summary"]
    for text in ("How rough is this road?", "How good is this estimate?", "ISO 8608 class",
                 "m/km", "RMS", "sensor gap", "peak dynamic", "LTR", "roughest 100 m"):
        assert text in summary, text
    # the answer is on the first screen, above the first figure
    assert 0 < seen["leadBottom"] < 1400
    assert seen["firstFigureTop"] > seen["leadBottom"]
    # one IRI table per wheel, a header and ten 100 m segments of the 1000 m drive each
    assert seen["iriTables"] == [11, 11, 11, 11]


def test_phone_width_has_no_horizontal_overflow(demo):
    seen = _probe(demo, 390, 844)
    assert seen["innerWidth"] == 390
    assert seen["scrollWidth"] <= seen["innerWidth"], seen["overflowing"][:10]
    assert seen["overflowing"] == []
    assert all(i["decoded"] for i in seen["images"])


def test_screenshot_is_a_full_width_png(demo):
    browser, out = demo
    shot = out / "screenshot.png"
    _chromium(browser, "--window-size=1400,1400", f"--screenshot={shot}",
              (out / "report.html").as_uri())
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", data[16:24]) == (1400, 1400)
