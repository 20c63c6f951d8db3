#!/usr/bin/env python3
"""Open the serve page in headless Chromium through ChromeDriver (Selenium) and check
what a responder sees. Usage: check.py URL RUN_DIR N_UAVS SCREENSHOT.png

Checks (each failure exits 1 with the reason):
  1. the heat-map canvas has non-blank pixels (at least half of the domain painted,
     at least 20 distinct colours: a real field, not a flat fill);
  2. the number of UAV markers equals N (the scenario's [[uavs]] count);
  3. moving the slider changes the state shown (the clock, the UAV markers and the
     heat-map pixels);
  4. the θ̂ chart has as many points per source as timeseries.csv has rows;
  5. at 1366 × 768 and 1920 × 1080 the three charts lie beside the map (to its right,
     their left and right edges inside the viewport), and at 900 px below it;
  6. no colour-bar label starts with a dash (it would read as a minus sign).
Then it saves a screenshot of the page (and one per width, beside it).
"""
import csv
import hashlib
import pathlib
import sys
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1480,1130", "--hide-scrollbars"]


def fail(msg):
    print(f"browser test FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def wait_for(driver, js, what, timeout=30.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = driver.execute_script(js)
        if v:
            return v
        time.sleep(0.1)
    fail(f"timed out after {timeout} s waiting for {what}")


def canvas_stats(driver):
    return driver.execute_script("""
      const c = document.getElementById('heatmap'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let painted = 0; const colours = new Set();
      for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0) { painted++; colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]); }
      let sample = [];
      for (let i = 0; i < d.length; i += 97 * 4) sample.push(d[i], d[i + 1], d[i + 2]);
      return [painted, colours.size, c.width * c.height, sample.join(',')];
    """)


def markers(driver):
    return driver.execute_script("""
      return Array.from(document.querySelectorAll('#overlay .uav-marker circle')).map(c => c.getAttribute('cx') + ',' + c.getAttribute('cy'));
    """)


def main():
    url, run_dir, n_uavs, shot = sys.argv[1], pathlib.Path(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    strategy_dir = next(p.parent for p in sorted(run_dir.glob("*/timeseries.csv")))
    with open(strategy_dir / "timeseries.csv", newline="") as f:
        rows = sum(1 for _ in csv.DictReader(f))
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for a in FLAGS:
        opts.add_argument(a)
    profile = tempfile.mkdtemp(prefix="spillsense-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        driver.get(url)
        wait_for(driver, "return document.body.dataset.ready === '1'", "the page to load its first state")
        err = driver.execute_script("return document.getElementById('note').textContent")
        if err.startswith("error"):
            fail(f"the page reports {err}")
        painted, colours, total, sample_end = canvas_stats(driver)
        domain_fraction = painted / total
        print(f"heat map: {painted} of {total} pixels painted, {colours} colours")
        # The domain is about 80 % of the canvas (a 34 px margin on 640 px).
        if domain_fraction < 0.5 or colours < 20:
            fail(f"heat map is blank or flat: {painted}/{total} pixels painted, {colours} distinct colours")
        m_end = markers(driver)
        print(f"UAV markers: {len(m_end)} (scenario N = {n_uavs})")
        if len(m_end) != n_uavs:
            fail(f"{len(m_end)} UAV markers on the map, the scenario has N = {n_uavs}")
        t_end = driver.execute_script("return document.getElementById('clock').dataset.t")
        driver.execute_script("""
          const s = document.getElementById('time'); s.value = 0; s.dispatchEvent(new Event('input'));
        """)
        wait_for(driver, f"return document.getElementById('clock').dataset.t !== '{t_end}'", "the clock to move")
        time.sleep(0.5)
        t0 = driver.execute_script("return document.getElementById('clock').dataset.t")
        m0 = markers(driver)
        sample0 = canvas_stats(driver)[3]
        print(f"slider: t = {t_end} s -> {t0} s; markers {m_end} -> {m0}")
        if m0 == m_end:
            fail("moving the slider did not move the UAV markers")
        if sample0 == sample_end:
            fail("moving the slider did not change the heat map")
        # Back to the end for the screenshot.
        driver.execute_script("""
          const s = document.getElementById('time'); s.value = s.max; s.dispatchEvent(new Event('input'));
        """)
        wait_for(driver, f"return document.getElementById('clock').dataset.t === '{t_end}'", "the clock to return")
        counts = driver.execute_script("""
          return Array.from(document.querySelectorAll('#chart-theta polyline.theta-line'))
            .map(p => p.getAttribute('points').trim().split(/\\s+/).filter(s => s).length);
        """)
        print(f"θ̂ chart: points per source {counts}; timeseries.csv rows {rows}")
        if not counts or any(c != rows for c in counts):
            fail(f"the θ̂ chart has {counts} points per source, timeseries.csv {rows} rows")
        labels = driver.execute_script(
            "return Array.from(document.querySelectorAll('#colorbar-ticks span')).map(s => s.textContent)")
        print(f"colour-bar labels: {labels}")
        if not labels or any(l.startswith("–") or l.startswith("- ") for l in labels):
            fail(f"colour-bar labels with a leading dash: {labels}")
        for (w, h, beside) in [(1366, 768, True), (1920, 1080, True), (900, 900, False)]:
            driver.set_window_size(w, h)
            wait_for(driver, f"return window.innerWidth <= {w} && window.innerWidth > {w} - 40", f"the window to be {w} px wide")
            time.sleep(0.3)
            geo = driver.execute_script("""
              const r = e => e.getBoundingClientRect();
              const map = r(document.getElementById('map-panel'));
              const charts = ['chart-theta', 'chart-errors', 'chart-plans'].map(id => r(document.getElementById(id)));
              return [window.innerWidth, map.left, map.right, map.bottom,
                      charts.map(c => [c.left, c.right, c.top, c.width])];
            """)
            vw, _, map_right, map_bottom, charts = geo
            print(f"{w} x {h}: viewport {vw} px, map right edge {map_right:.0f}, charts (left, right, top, width) {[[round(v) for v in c] for c in charts]}")
            for (left, right, top, width) in charts:
                if beside:
                    if not (left >= map_right - 1 and right <= vw + 0.5 and width >= 300):
                        fail(f"at {w} x {h} a chart is not beside the map inside the viewport: left {left}, right {right}, viewport {vw}, map right {map_right}")
                elif not top >= map_bottom - 1:
                    fail(f"at {w} x {h} the charts are not stacked below the map: top {top}, map bottom {map_bottom}")
            side = str(pathlib.Path(shot).with_name(f"{pathlib.Path(shot).stem}-{w}x{h}.png"))
            pathlib.Path(side).parent.mkdir(parents=True, exist_ok=True)
            driver.save_screenshot(side)
        driver.set_window_size(1480, 1130)
        time.sleep(0.3)
        pathlib.Path(shot).parent.mkdir(parents=True, exist_ok=True)
        if not driver.save_screenshot(shot):
            fail(f"could not write the screenshot {shot}")
        print(f"screenshot: {shot}")
    finally:
        driver.quit()
    print("browser test passed: 6 checks")


if __name__ == "__main__":
    main()
