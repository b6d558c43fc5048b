"""`syncgen report`: one self-contained HTML page, checked in a real (headless) Chromium.

Every report is checked for its loop margins too: the margins section lists that run's `margins.*`
checks (failing first) and shows one Bode and one Nyquist plot per plant, as PNG data: URIs.

The browser check (tests/report_browser.py, the DevTools protocol over a pipe) fails a page on any
console error, uncaught exception or browser error log entry (a resource that did not load, a CSP
violation), and on any <img> without a natural size; the first tests prove it catches each.
"""

import base64
import io
import json
import math
import os
import re
import subprocess
import sys

import pytest

from conftest import ROOT, SPECS
from report_browser import INSTALL_HINT, Browser, broken_images, find_chromium
from syncgen.check import report as rp
from syncgen.check.margins import judged
from syncgen.check.report_header import parse_header
from syncgen.check.verify import Check, Report
from syncgen.emit import codegen
from syncgen.spec.loader import load
from syncgen.synthesis.law import design

COUPLED_CONTROL = ROOT / "specs" / "paper4_coupled_control.yaml"
TASK = ROOT / "specs" / "arm2_circle.yaml"
GANTRY = ROOT / "specs" / "gantry2.yaml"
GOOD_PNG = ("data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8DwHwAFBQIAX8jx0g"
            "AAAABJRU5ErkJggg==")


def _png(width=300, height=200) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.effect_noise((width, height), 64).convert("RGB").save(buf, "png")   # noise: half the bytes, half the rows
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


GOOD_PNG_300 = _png()
CSP = """<meta http-equiv="Content-Security-Policy" content="default-src 'none'; img-src data:; style-src 'unsafe-inline'">"""


@pytest.fixture(scope="module")
def browser():
    exe = find_chromium()
    if exe is None:
        pytest.fail(INSTALL_HINT)
    b = Browser(exe)
    yield b
    b.close()


def run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=300)


def page(tmp_path, body, name="p.html", head=""):
    path = tmp_path / name
    path.write_text(f"<!DOCTYPE html><html><head><title>t</title>{head}</head><body>{body}</body></html>")
    return path


# --- the browser check can fail ------------------------------------------------------------------

def test_browser_check_passes_a_clean_page(browser, tmp_path):
    r = browser.load(page(tmp_path, f'<p>fine</p><img src="{GOOD_PNG}">', head=CSP))
    assert r.errors == [] and broken_images(r.facts) == [] and len(r.facts["images"]) == 1


def test_browser_check_catches_a_broken_image(browser, tmp_path):
    r = browser.load(page(tmp_path, '<img src="data:image/png;base64,iVBORw0KGgoAAAAnotapng">'))
    assert len(broken_images(r.facts)) == 1
    whole = base64.b64decode(GOOD_PNG_300.split(",")[1])
    half = "data:image/png;base64," + base64.b64encode(whole[:len(whole) // 2]).decode()
    r = browser.load(page(tmp_path, f'<img src="{GOOD_PNG_300}"><img src="{half}">'))
    whole_img, half_img = r.facts["images"]
    assert whole_img["transparent"] == 0 and half_img["transparent"] > 0
    assert half_img["width"] == 300 and broken_images(r.facts) == [half_img]     # size known, half drawn
    r = browser.load(page(tmp_path, '<img src="missing.png">'))
    assert len(broken_images(r.facts)) == 1
    assert any("ERR_FILE_NOT_FOUND" in e for e in r.errors), r.errors


def test_browser_check_catches_console_errors_and_exceptions(browser, tmp_path):
    r = browser.load(page(tmp_path, '<script>console.error("boom")</script>'))
    assert r.errors == ["console.error: boom"]
    r = browser.load(page(tmp_path, '<script>throw new Error("uncaught")</script>'))
    assert len(r.errors) == 1 and "uncaught" in r.errors[0]
    # with the report's policy an injected script does not run, and the violation is an error too
    r = browser.load(page(tmp_path, '<script>document.title = "ran"</script>', head=CSP))
    assert r.facts["title"] == "t" and any("Content Security Policy" in e for e in r.errors), r.errors


# --- the report -----------------------------------------------------------------------------------

def plots_of(spec_path) -> int:
    """The figures a report shows: four, and the velocity estimate's for a spec with sensors."""
    return 4 + (load(spec_path).sensors is not None)


def plants_of(spec_path) -> list[str]:
    """The plants the margins are computed at: the nominal, the simulation's when it scales the inertia, the arm's
    linearized rigid-body dynamics when the plant has them, and the compliant plant when an axis is a two-mass
    drive."""
    plant = load(spec_path).simulation.plant
    return (["nominal"] + ["simulated_inertia"] * any(s != 1.0 for s in plant.inertia_scale)
            + ["rigid_body"] * (plant.dynamics is not None) + ["compliant"] * plant.any_compliant)


def _assert_rendered(r, spec_path):
    """No error, every image decodes (the simulation's and the margins'), no script, and the margins
    section is the real one: its checks, one Bode and one Nyquist plot per plant, its explanation."""
    plants = plants_of(spec_path)
    assert r.errors == [], r.errors
    assert len(r.facts["images"]) == plots_of(spec_path) + 2 * len(plants), r.facts["images"]
    assert broken_images(r.facts) == [], r.facts["images"]
    assert all(i["src"].startswith("data:image/png;base64,") for i in r.facts["images"])
    assert r.facts["scripts"] == 0
    m = r.facts["margins"]
    assert not m["placeholder"]
    assert [(i["kind"], i["plant"]) for i in m["images"]] == [(k, p) for p in plants for k in ("bode", "nyquist")]
    assert all(i["width"] > 0 and i["height"] > 0 and i["transparent"] == 0 for i in m["images"]), m["images"]
    names = [row[1] for row in m["checks"]]
    assert "margins.closure" in names
    assert {n.rsplit(".", 1)[1] for n in names if n.count(".") == 2} == set(plants)
    assert "broken at the plant input" in m["what"] and "acceptance" in m["what"]
    assert ("simulation.plant.inertia_scale" in m["what"]) == ("simulated_inertia" in plants)
    assert ("simulation.plant.load_inertia" in m["what"]) == ("compliant" in plants)
    assert ("simulation.plant.dynamics" in m["what"]) == ("rigid_body" in plants)
    assert m["notJudged"] == (not judged(load(spec_path)))


def _assert_margins_are_the_report(rows, report: Report):
    """The margins section's table against the margins.* checks of that run, failing first."""
    records = [c for c in json.loads(json.dumps(report.as_dict()))["checks"] if c["name"].startswith("margins.")]
    want = [c for c in records if not c["passed"]] + [c for c in records if c["passed"]]
    assert want and [row[1] for row in rows] == [c["name"] for c in want]
    for (verdict, name, figure, threshold, path, detail), c in zip(rows, want):
        assert (verdict, threshold, path) == ("PASS" if c["passed"] else "FAIL", c["threshold"], c["path"]), name
        assert figure == rp.figure_text(c["value"]) and detail.strip() == c["detail"].strip(), name


MARGIN_IMG = re.compile(r'<img src="(data:image/png;base64,[^"]*)" width="(\d+)" height="(\d+)" alt="[^"]*" '
                        r'data-kind="(\w+)" data-plant="(\w+)">')


def _assert_margin_pngs(html: str, spec_path, dpi=rp.REPORT_DPI):
    """The margins' images decode as PNGs (in Python, apart from the browser), one Bode and one Nyquist per
    plant, each shown at the simulation plots' scale (its pixels x dpi / the resolution it records)."""
    from PIL import Image

    section = html[html.index('<h2 id="margins">'):html.index('<h2 id="api">')]
    found = MARGIN_IMG.findall(section)
    assert [(k, p) for *_, k, p in found] == [(k, p) for p in plants_of(spec_path) for k in ("bode", "nyquist")]
    for uri, width, height, kind, plant in found:
        data = base64.b64decode(uri.split(",", 1)[1], validate=True)
        assert data[:8] == b"\x89PNG\r\n\x1a\n", (kind, plant)
        Image.open(io.BytesIO(data)).verify()
        with Image.open(io.BytesIO(data)) as im:
            im.load()
            scale = dpi / im.info["dpi"][0]
            assert (int(width), int(height)) == (round(im.width * scale), round(im.height * scale)), (kind, plant)
            assert im.width >= 600 and im.height >= 400, (kind, plant, im.size)


def _assert_table_is_the_report(rows, report: Report):
    """The page's checks table (as the browser shows it) against verify --json's records of that run."""
    records = json.loads(json.dumps(report.as_dict()))["checks"]
    want = [c for c in records if not c["passed"]] + [c for c in records if c["passed"]]
    assert [row["cells"][1] for row in rows] == [c["name"] for c in want]
    for row, c in zip(rows, want):
        verdict, name, figure, threshold, path, detail = row["cells"]
        assert (verdict, threshold, path) == ("PASS" if c["passed"] else "FAIL", c["threshold"], c["path"]), name
        assert json.loads(row["exact"]) == c["value"] or (c["value"] != c["value"]), name   # NaN != NaN
        value = c["value"]
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            assert float(figure) == pytest.approx(value, rel=1e-5, abs=1e-300), name
        elif isinstance(value, str):
            assert figure == value, name
        assert detail.strip() == c["detail"].strip(), name


@pytest.mark.parametrize("spec_path", [COUPLED_CONTROL, TASK], ids=lambda p: p.stem)
def test_report_renders_and_equals_verify_json(browser, tmp_path, spec_path):
    out = tmp_path / "report.html"
    path, report = rp.write_report(load(spec_path), out)
    assert path == out and not [p for p in tmp_path.iterdir() if p != out]     # no temporary left
    r = browser.load(out, screenshot=True)
    _assert_rendered(r, spec_path)
    _assert_table_is_the_report(r.facts["checks"], report)
    _assert_margins_are_the_report(r.facts["margins"]["checks"], report)
    _assert_margin_pngs(out.read_text(), spec_path)
    assert r.screenshot[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "report.png").write_bytes(r.screenshot)
    assert r.facts["specText"] == spec_path.read_text()


def test_failing_checks_come_first_and_the_summary_says_so():
    spec = load(COUPLED_CONTROL)
    checks = (Check("a.pass", 1.0, "<= 2", True, "x"), Check("b.fail", 3.0, "<= 2", False, "y", "too big"),
              Check("c.pass", "yes", "finite", True), Check("d.fail", None, "<= 1", False))
    html = rp.render(spec, "text", Report("s.yaml", checks, 0.5), None, None, note="none asked")
    assert re.findall(r'data-check="([^"]+)"', html) == ["b.fail", "d.fail", "a.pass", "c.pass"]
    assert "2 of 4 checks FAILED" in html and "No plots: none asked" in html


def test_the_margins_section_shows_the_margin_checks_failing_first_and_says_what_the_loops_are():
    spec = load(COUPLED_CONTROL)
    checks = (Check("stability.x", 1.0, "< 1", True),
              Check("margins.q1.nominal", "PM 50", "Ms<=2 PM>=45", True, "acceptance", "loop broken at q1"),
              Check("margins.q2.nominal", "PM 20", "Ms<=2 PM>=45", False, "acceptance.phase_margin_min", "short"),
              Check("margins.e_s[0].simulated_inertia", "PM 60", "Ms<=2 PM>=45", True, "acceptance"),
              Check("margins.closure", 1e-15, "<= 1e-09", True))
    html = rp.render(spec, "text", Report("s.yaml", checks, 0.5), None, None, note="none asked")
    section = html[html.index('<h2 id="margins">'):html.index('<h2 id="api">')]
    assert re.findall(r'data-check="([^"]+)"', section) == [
        "margins.q2.nominal", "margins.q1.nominal", "margins.e_s[0].simulated_inertia", "margins.closure"]
    assert "acceptance.phase_margin_min" in section and "bode-placeholder" not in html
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", section))
    acc = spec.acceptance
    assert "broken at the plant input, the other loops closed" in text
    assert "(q1, q2)" in text and "(e_s[0])" in text and "at the nominal inertia and at the simulation" in text
    assert (f"Ms &lt;= {acc.sensitivity_peak_max:g}, phase margin &gt;= {acc.phase_margin_min:g} deg, "
            f"gain margin &gt;= {acc.gain_margin_min:g} dB") in text
    assert "Not judged" not in text and "No margin plots: none were drawn" in text
    sliding = load(ROOT / "specs" / "paper4_sliding.yaml")
    assert not judged(sliding)
    html = rp.render(sliding, "text", Report("s.yaml", checks, 0.5), None, None, margin_note="not drawn here")
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", html))
    assert "Not judged." in text and "control.law sliding" in text and "linear part's" in text
    assert "No margin plots: not drawn here" in text


def test_margin_images_are_one_bode_and_one_nyquist_per_plant_at_the_report_scale():
    from syncgen.check.margins import margins

    spec = load(GANTRY)
    images = rp.margin_images(spec, margins(design(spec)))
    assert [(i["kind"], i["plant"]) for i in images] == [(k, p) for p in plants_of(GANTRY) for k in ("bode", "nyquist")]
    html = rp.render(spec, "text", Report("s.yaml", (), 0.5), [{"kind": "k", "title": "t", "width": 1, "height": 1,
                                                               "uri": GOOD_PNG}], None, margin_plots=images)
    _assert_margin_pngs(html, GANTRY)
    numbers = re.findall(r"<figcaption>Figure (\d+) ", html)
    assert numbers == [str(k) for k in range(1, 2 + len(images))]
    with pytest.raises(ValueError):
        rp.png_display_size(b"GIF89a" + bytes(30))


def test_hostile_spec_text_is_escaped(browser, tmp_path):
    text, n = re.subn(r"description: >\n(  .*\n)+",
                      'description: "<script>console.error(1)</script><img src=x onerror=alert(2)> &amp;"\n',
                      GANTRY.read_text(), count=1)
    text = text.replace("  - {name: left,", '  # </pre><script>console.error("axis")</script><b id="x">\n  - {name: left,', 1)
    assert n == 1 and "</pre><script>" in text
    spec_path = tmp_path / "hostile.yaml"
    spec_path.write_text(text)
    out = tmp_path / "hostile.html"
    rp.write_report(load(spec_path), out)
    html = out.read_text()
    assert "<script" not in html.lower() and "<b id" not in html
    r = browser.load(out)
    _assert_rendered(r, spec_path)
    assert r.facts["specText"] == text
    assert r.facts["description"] == "<script>console.error(1)</script><img src=x onerror=alert(2)> &amp;"


def test_the_c_api_lists_every_symbol_of_the_header_with_its_meaning(browser, tmp_path):
    spec = load(COUPLED_CONTROL)
    header = codegen.render(design(spec))["paper4_coupled_control.h"].decode()
    symbols = parse_header(header)
    names = [s.name for s in symbols]
    declared = re.findall(r"^#define (\w+) \S", header, re.M) + re.findall(r"^\w[\w ]*?\b(\w+)\(", header, re.M)
    declared = [d for d in declared if d not in ("defined",)]
    assert declared and set(declared) <= set(names)
    assert all(s.doc for s in symbols), [s.name for s in symbols if not s.doc]
    step = next(s for s in symbols if s.name == "paper4_coupled_control_step")
    assert step.kind == "function" and "tau must not alias an input" in step.doc
    assert "dref[PAPER4_COUPLED_CONTROL_N_AXES]" in step.declaration
    out = tmp_path / "r.html"
    rp.write_report(spec, out)
    assert browser.load(out).facts["apiSymbols"] == names


def test_sweep_results_are_shown(browser, tmp_path):
    out = tmp_path / "sweep.html"
    r = run("report", ROOT / "specs" / "paper4_coupled_error.yaml", "-o", out, "--sweep", "3", "--seed", "5")
    assert r.returncode == 0, r.stderr
    html = out.read_text()
    assert 'id="robustness-table"' in html and "robustness.pass_rate" in html and "of 3 runs meet acceptance" in html
    _assert_rendered(browser.load(out), ROOT / "specs" / "paper4_coupled_error.yaml")


# --- the command: exit status, atomic write ----------------------------------------------------------

def test_cli_writes_the_report_exit_0_even_when_checks_fail(browser, tmp_path):
    spec = tmp_path / "strict.yaml"
    spec.write_text(GANTRY.read_text().replace("settling_time_max: 1.0", "settling_time_max: 1.0e-6"))
    out = tmp_path / "strict.html"
    r = run("report", spec, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "checks FAILED" in r.stdout
    rows = browser.load(out).facts["checks"]
    assert rows[0]["cells"][0] == "FAIL" and rows[0]["cells"][1].startswith("acceptance.settling_time.")


def test_cli_page_numbers_equal_verify_json(browser, tmp_path):
    out = tmp_path / "g.html"
    assert run("report", GANTRY, "-o", out).returncode == 0
    verify = run("verify", GANTRY, "--json")
    data = json.loads(verify.stdout)
    report = Report(data["spec"], tuple(Check(**c) for c in data["checks"]), data["elapsed_s"])
    _assert_table_is_the_report(browser.load(out).facts["checks"], report)


def test_cli_exit_codes_and_nothing_half_written(tmp_path):
    out = tmp_path / "r.html"
    out.write_text("previous")
    bad = tmp_path / "bad.yaml"
    bad.write_text("syncgen: 1\nname: x\n")
    assert run("report", bad, "-o", out).returncode == 2
    r = run("report", COUPLED_CONTROL, "-o", out, env={"CC": "no-such-compiler-xyz"})
    assert r.returncode == 3 and "no-such-compiler-xyz" in r.stderr
    r = run("report", COUPLED_CONTROL, "-o", tmp_path / "missing" / "r.html")
    assert r.returncode == 3 and "cannot write the report" in r.stderr
    r = run("report", COUPLED_CONTROL, "-o", tmp_path)
    assert r.returncode == 3 and "it is a folder" in r.stderr
    assert out.read_text() == "previous" and sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "r.html"]
    assert run("report", COUPLED_CONTROL, "-o", out).returncode == 0 and out.read_text().startswith("<!DOCTYPE html>")


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_every_example_spec_renders(browser, tmp_path, spec_path):
    out = tmp_path / f"{spec_path.stem}.html"
    rp.write_report(load(spec_path), out, dpi=60)
    _assert_rendered(browser.load(out), spec_path)
    _assert_margin_pngs(out.read_text(), spec_path, dpi=60)
