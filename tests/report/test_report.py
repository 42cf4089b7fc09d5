"""``cosim report``: the page of a run and of a sweep, opened in headless Chromium.

What is checked against an independent reference: the curves the page's script drew (the SVG
paths in the DOM after the script ran) are an affine image of the rows of results.csv / the
figures of sweep.csv, read back with numpy; the screenshot shows a curve across the plot's whole
width; the page fetches nothing (no script from a network)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import html as lxml_html

import cosim
from tests.helpers import ROOT, run_cli
from tests.helpers.headless import dump_dom, needs_chromium, screenshot

LQR = ROOT / "scenarios" / "pendulum_lqr.toml"
_POINT = re.compile(r"[ML](-?[\d.]+) (-?[\d.]+)")


def _points(path_el) -> np.ndarray:
    """The (x, y) pixel coordinates of an SVG path's M/L commands, shape (n, 2)."""
    return np.array([[float(a), float(b)] for a, b in _POINT.findall(path_el.get("d"))])


def _affine_residual(pixels: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Fit pixels = a * values + b; (a, largest residual in px)."""
    a, b = np.polyfit(values, pixels, 1)
    return float(a), float(np.max(np.abs(a * values + b - pixels)))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report") / "run"
    result = cosim.run(LQR, out, {"simulation.stop_time": 2.0}, plots=False)
    assert result.ok
    return out


def test_run_page_is_self_contained(run_dir):
    page = cosim.report(run_dir)
    assert page == run_dir / "report.html"
    text = page.read_text()
    assert not re.search(r"<script[^>]+src=", text), "a script is fetched"
    assert set(re.findall(r"https?://[^'\"\s]+", text)) == {"http://www.w3.org/2000/svg"}  # a name
    assert "plant.theta1" in text and "[components.ctrl]" in text  # data and the scenario


@needs_chromium
def test_run_page_draws_the_recorded_rows(run_dir):
    page = cosim.report(run_dir)
    dom = lxml_html.fromstring(dump_dom(page.as_uri()))
    rows = cosim.load(run_dir).to_pandas()
    paths = {p.get("data-name"): p for p in dom.xpath("//svg//path[contains(@class, 'series')]")}
    assert set(paths) == {"plant.x", "plant.theta1", "plant.theta2", "plant.v", "plant.omega1",
                          "plant.omega2"}  # the first six columns are shown when the page opens
    heading = [h.text_content() for h in dom.xpath("//div[@class='panel']/h3")]
    assert "plant.theta1 [rad]" in heading and "plant.v [m/s]" in heading  # units from the FMU
    time = rows.index.to_numpy()
    for name, el in paths.items():
        px = _points(el)
        assert len(px) == len(rows) == 201
        ax, rx = _affine_residual(px[:, 0], time)
        ay, ry = _affine_residual(px[:, 1], rows[name].to_numpy())
        assert ax > 0 and rx < 0.2, name          # time to the right, every row where it belongs
        assert ay < 0 and ry < 0.2, name          # values upwards, within the 0.1 px rounding


@needs_chromium
def test_run_page_screenshot_shows_curves(run_dir, tmp_path):
    from matplotlib.image import imread

    png = screenshot(cosim.report(run_dir).as_uri(), tmp_path / "run.png")
    img = imread(png)[..., :3]
    # the series colour #1f77b4 (31, 119, 180); the checkboxes above the plots are not in rows > 250
    blue = (np.abs(img[..., 0] - 31 / 255) < 0.12) & (np.abs(img[..., 1] - 119 / 255) < 0.12) & \
           (np.abs(img[..., 2] - 180 / 255) < 0.12)
    plot_band = blue[250:, 100:1140]
    covered = plot_band.any(axis=0).mean()
    assert covered > 0.95, f"a curve covers only {covered:.0%} of the plot width"


#: the pointer over the middle of the first plot (its readout), then a drag over its first quarter
POINTER = """(() => {
  const first = () => document.querySelector('#panels svg.plot');
  const rects = first().querySelectorAll('rect'), hit = rects[rects.length - 1];
  const r = hit.getBoundingClientRect();
  const at = f => ({clientX: r.left + f * r.width, clientY: r.top + r.height / 2, bubbles: true});
  hit.dispatchEvent(new MouseEvent('mousemove', at(0.5)));
  const readout = first().querySelector('text.readout').textContent;
  hit.dispatchEvent(new MouseEvent('mousedown', at(0.0)));
  hit.dispatchEvent(new MouseEvent('mouseup', at(0.25)));
  const labels = [...document.querySelectorAll('#panels svg.plot')].map(
    svg => [...svg.querySelectorAll('text')].map(t => t.textContent));
  return {readout: readout, labels: labels};
})()"""


@needs_chromium
def test_run_page_reads_values_and_zooms(run_dir):
    """In the browser: the pointer at t = 1 s reads plant.x of results.csv at 1 s; a drag over
    the first quarter zooms every plot to 0..0.5 s."""
    pytest.importorskip("tornado")  # the DevTools client of tests/helpers/headless.py
    from tests.helpers.headless import evaluate_when

    page = evaluate_when(cosim.report(run_dir).as_uri(), POINTER, lambda v: bool(v), timeout_s=60)
    x_at_1 = cosim.load(run_dir).to_pandas()["plant.x"].loc[1.0]
    assert page["readout"] == f"time = 1:  plant.x = {float(f'{x_at_1:.4g}'):g}"
    for labels in page["labels"]:   # x ticks 0 ... 0.5 on every plot, nothing up to 2 s
        assert "0.5" in labels and "1.5" not in labels and "2" not in labels[:12]


def test_a_failed_run_reports_its_failure_and_its_rows(tmp_path, failing_fmu):
    """``--report`` on a run that fails: the page says component, time and reason, and holds
    the rows up to the failure."""
    import json
    import shutil

    shutil.copy(failing_fmu, tmp_path / "failing.fmu")
    (tmp_path / "s.toml").write_text('[simulation]\nstop_time = 2.0\nstep = 0.1\n[components.tank]\n'
                                     'fmu = "failing.fmu"\nparameters = { fail_time = 0.5 }\n')
    r = run_cli("run", "s.toml", "--out", "o", "--report", "--no-plots", cwd=tmp_path)
    assert r.returncode == 1 and (tmp_path / "o" / "report.html").is_file(), r.stderr
    text = (tmp_path / "o" / "report.html").read_text()
    assert "failed: component &#x27;tank&#x27; failed at t = 0.5 s" in text
    data = json.loads(re.search(r'id="cosim-data">(.*?)</script>', text, re.S).group(1))
    assert data["time"] == [0.0, 0.1, 0.2, 0.3, 0.4]          # the rows kept before the failure


def test_report_of_a_directory_without_a_run_is_one_line(tmp_path):
    r = run_cli("report", str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "not a run's or a sweep's results directory" in r.stderr


SWEEP = LQR.read_text().replace("stop_time = 5.0", "stop_time = 1.0") + \
    '\n[sweep]\n"components.plant.parameters.theta1_0" = [0.02, 0.05, 0.1]\n'


@needs_chromium
def test_sweep_report_and_progress(tmp_path):
    """One sweep through the CLI: its plain progress lines (stderr is a pipe) and its page, whose
    markers are an affine image of sweep.csv's regulation_cost; each run's page is linked."""
    scenario = tmp_path / "sweep.toml"
    scenario.write_text(SWEEP)
    r = run_cli("sweep", str(scenario), "--out", str(tmp_path / "sw"), "--workers", "1", "--report",
                cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert any("building FMU pendulum" in line for line in lines)
    assert any("starting a local Dask cluster (1 worker)" in line for line in lines)
    done = [re.search(r"(\d+)/3 runs", line) for line in lines]
    assert [int(m.group(1)) for m in done if m] == [1, 2, 3]
    assert "ETA" in lines[-1] and "\r" not in r.stderr
    table = cosim.load(tmp_path / "sw").to_pandas()
    dom = lxml_html.fromstring(dump_dom((tmp_path / "sw" / "report.html").as_uri()))
    panel = [p for p in dom.xpath("//div[@class='panel']")
             if p.xpath("h3")[0].text_content().startswith("regulation_cost vs")][0]
    cy = np.array([float(c.get("cy")) for c in panel.xpath(".//circle")])
    cx = np.array([float(c.get("cx")) for c in panel.xpath(".//circle")])
    theta = table["components.plant.parameters.theta1_0"].to_numpy()
    assert _affine_residual(cx, theta)[1] < 0.01
    a, res = _affine_residual(cy, table["regulation_cost"].to_numpy())
    assert a < 0 and res < 0.01
    links = dom.xpath("//table//a/@href")
    assert links == [f"run_00{i}/report.html" for i in range(3)]
    assert all((tmp_path / "sw" / link).is_file() for link in links)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
