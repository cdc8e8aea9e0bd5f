#!/usr/bin/env python3
"""End-to-end test of the live monitor with a real headless browser (issue 16).

    /usr/bin/python3 tests/monitor/browser_e2e.py --vsds build/bin/vsds --source . --work DIR

Starts `vsds run --monitor --realtime` on the simulated rig (case 1 at 1.3 times its linear flutter
onset, a config synthesized from reports/demo/design.json, a tunnel that spins down fast), opens
the printed URL in headless chromium through chromium-driver and selenium, and checks:

  1. the page shows the run live (state RUNNING, the config hash and the scenario of the run);
  2. a plunge damping change made on the page's form is accepted, appears in the log (its
     `live_change` column and its trailer line, with the loop time it took effect) and in the
     summary, and the LCO amplitude after it is smaller than before (more damping);
  3. the page's Stop button brings the run to its safe stop (cause operator, stop path restrain,
     final state SAFE, at rest), and the page's final figures (state, records written and dropped,
     step-time p50/p99/max) equal the run's own summary.

Saves the pages as monitor_e2e.png and view_e2e.png in --screenshots (default: the work folder;
`bash build.sh bench` passes reports/monitor, so a test run never rewrites tracked files). Exits 77 (CTest: skipped) with a message when
chromium, chromium-driver or python3-selenium is absent.
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

SKIP = 77


def skip(why):
    print(f"SKIPPED: {why}")
    sys.exit(SKIP)


def fail(why):
    print(f"FAILED: {why}")
    sys.exit(1)


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        fail(what)


def run_vsds(vsds, *args):
    p = subprocess.run([vsds, *args], capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        fail(f"vsds {' '.join(args)}: exit {p.returncode}: {p.stderr.strip()}")
    return p.stdout


def read_log(path, raw=False):
    """The run log: metadata lines (repeated keys kept in order), columns, rows (of numbers, or of
    the cells as written when raw)."""
    meta, changes, cols, rows = {}, [], None, []
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("# "):
                key, _, value = line[2:].partition(": ")
                if key == "live_change":
                    changes.append(json.loads(value))
                else:
                    meta[key] = value
                continue
            cells = line.split(",")
            if cols is None:
                cols = cells
            else:
                rows.append(cells if raw else [float(c) for c in cells])
    return meta, changes, cols, rows


def amplitude(t, h, t0, t1):
    """Half the peak-to-peak of h over [t0, t1]."""
    window = [v for tv, v in zip(t, h) if t0 <= tv <= t1]
    return 0.5 * (max(window) - min(window)) if window else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vsds", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--screenshots", help="folder for the pages' screenshots (default: --work)")
    a = ap.parse_args()
    a.screenshots = os.path.abspath(a.screenshots or a.work)
    a.source, a.work, a.vsds = (os.path.abspath(p) for p in (a.source, a.work, a.vsds))

    chromium = shutil.which("chromium")
    driver_path = shutil.which("chromedriver")
    if not chromium or not driver_path:
        skip("chromium or chromium-driver is not installed (Debian packages chromium, chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.by import By
        from selenium.webdriver.support.ui import Select, WebDriverWait
    except ImportError:
        skip("python3-selenium is not installed (Debian package python3-selenium)")

    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    demo = os.path.join(a.source, "reports", "demo")
    # The demo's design with absolute paths, synthesized here (the committed controller.json may
    # predate the current config format).
    design = json.load(open(os.path.join(demo, "design.json")))
    for dof in ("plunge", "pitch"):
        design["dofs"][dof]["model"] = os.path.join(demo, design["dofs"][dof]["model"])
    design["meso"]["file"] = os.path.join(demo, design["meso"]["file"])
    design["restrain"]["airfoil"] = os.path.join(demo, design["restrain"]["airfoil"])
    design_path = os.path.join(a.work, "design.json")
    json.dump(design, open(design_path, "w"))
    config = os.path.join(a.work, "controller.json")
    run_vsds(a.vsds, "synthesize", "--design", design_path, "--out", config)
    bounds = json.load(open(config))["dofs"]["plunge"]["live_bounds"]["damping"]

    # Case 1 at 1.3 times its linear flutter onset.
    case1 = os.path.join(a.source, "data", "scenarios", "case1.json")
    flutter = json.loads(run_vsds(a.vsds, "flutter", "--scenario", case1, "--json"))
    onset = flutter["flutter_speed_mps"]
    scenario = json.load(open(case1))
    scenario["airspeed_mps"] = 1.3 * onset
    scenario["name"] = "case1_x1.3"
    scenario_path = os.path.join(a.work, "case1_x1.3.json")
    json.dump(scenario, open(scenario_path, "w"))
    damping_before = scenario["virtual"]["plunge"]["damping"]
    # 19 kg/s: inside the default bound, and a law the force loop still tracks
    # (src/common/live_bounds.h has the measurement).
    damping_after = 19.0
    check(bounds[0] <= damping_after <= bounds[1],
          f"plunge damping {damping_after} within the config's live_bounds {bounds}")
    rig = json.load(open(os.path.join(a.source, "data", "rig", "default.json")))
    rig["tunnel"]["wind_down_mps_per_s"] = 20.0  # a short restrained hold after the stop
    rig_path = os.path.join(a.work, "rig.json")
    json.dump(rig, open(rig_path, "w"))

    log = os.path.join(a.work, "run.csv")
    summary_path = os.path.join(a.work, "summary.json")
    # Real time on a shared CI machine: overruns are measured, not budgeted (the stop under test
    # is the operator's). The duration is a bound; the page's Stop button ends the run.
    proc = subprocess.Popen(
        [a.vsds, "run", "--config", config, "--scenario", scenario_path, "--rig-params", rig_path,
         "--duration", "60", "--realtime", "--priority", "0", "--overrun-consecutive", "1000000000",
         "--overrun-total", "1000000000", "--log", log, "--summary", summary_path,
         "--monitor", "127.0.0.1:0", "--monitor-linger", "4"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url = None
    t_start = time.time()
    while url is None and time.time() - t_start < 60:
        line = proc.stderr.readline()
        if not line:
            break
        print("vsds:", line.rstrip())
        m = re.search(r"monitor at (http://\S+)", line)
        if m:
            url = m.group(1)
    if url is None:
        proc.kill()
        fail("vsds run printed no monitor URL")

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1400,1100"):
        opts.add_argument(arg)
    browser = webdriver.Chrome(service=Service(driver_path), options=opts)
    try:
        browser.get(url)
        wait = WebDriverWait(browser, 60, poll_frequency=0.1)
        text = lambda id_: browser.find_element(By.ID, id_).text
        def loop_time():
            try:
                return float(text("t"))
            except ValueError:
                return -1.0
        wait.until(lambda b: text("state") == "RUNNING")
        check(text("state") == "RUNNING", "the page shows the run RUNNING")
        check(text("scenario") == "case1_x1.3", "the page shows the scenario")
        check(text("mode") == "live run", "the page is live")
        # Let the LCO grow and settle, then raise the plunge damping from the page's form.
        wait.until(lambda b: loop_time() >= 4.0)
        Select(browser.find_element(By.ID, "param")).select_by_value("plunge.damping")
        browser.find_element(By.ID, "value").send_keys(str(damping_after))
        ramp = browser.find_element(By.ID, "ramp")
        ramp.clear()
        ramp.send_keys("0.5")
        t_click = loop_time()
        browser.find_element(By.ID, "apply").click()
        wait.until(lambda b: text("set_result") != "")
        check("accepted" in browser.find_element(By.ID, "set_result").get_attribute("class"),
              f"the page's change is accepted: {text('set_result')}")
        wait.until(lambda b: "in effect from t = " in text("changes") and "t = -" not in text("changes"))
        print("page:", text("changes"))
        # An out-of-range value from the page is refused with the reason.
        browser.find_element(By.ID, "value").clear()
        browser.find_element(By.ID, "value").send_keys(str(bounds[1] * 2))
        browser.find_element(By.ID, "apply").click()
        wait.until(lambda b: "refused" in text("set_result"))
        check("outside the config's live_bounds" in text("set_result"),
              f"an out-of-range change is refused: {text('set_result')}")
        wait.until(lambda b: loop_time() >= t_click + 4.5)
        browser.find_element(By.ID, "stop").click()
        wait.until(lambda b: text("cmd_result") != "")
        check("requested" in text("cmd_result"), "the page's stop is requested")
        wait.until(lambda b: text("state") in ("STOPPING", "RESTRAINED", "RELEASING", "SAFE"))
        wait.until(lambda b: text("finished").startswith("finished"))
        shot = os.path.join(a.screenshots, "monitor_e2e.png")
        os.makedirs(os.path.dirname(shot), exist_ok=True)
        browser.save_screenshot(shot)
        print("screenshot:", shot)
        page = {k: text(k) for k in ("state", "stop_path", "records_written", "records_dropped",
                                     "step_p50", "step_p99", "step_max", "config_hash", "fault", "overruns",
                                     "finished")}
    finally:
        browser.quit()
    out, err = proc.communicate(timeout=120)
    print(out)
    check(proc.returncode == 0, f"vsds run exits 0 (got {proc.returncode}: {err.strip()[-300:]})")

    s = json.load(open(summary_path))
    print("page:", page)
    check(page["state"] == s["final_state"] == "SAFE", "page and summary: final state SAFE")
    check(page["finished"] == "finished: SAFE", "the page says the run finished SAFE")
    check(page["config_hash"] == s["config_hash"], "page and summary: config hash")
    check(page["stop_path"] == s["stop"]["path"] == "restrain", "page and summary: stop path restrain")
    check(s["stop"]["cause"] == "operator", "the summary's stop cause is the operator's")
    check(s["stop"]["at_rest_after_s"] is not None, "the airfoil is at rest after the stop")
    check(page["fault"] == "none", "no fault")
    check(int(page["records_written"]) == s["log"]["records_written"],
          "page and summary: records written")
    check(int(page["records_dropped"]) == s["log"]["records_dropped"],
          "page and summary: records dropped")
    # The page's step-time figures come from the same records' histogram as the summary's (equal
    # up to the page's rounding to whole ns).
    for key, name in (("step_p50", "p50"), ("step_p99", "p99"), ("step_max", "max")):
        check(abs(float(page[key]) - s["step_time_ns"][name]) <= 0.5 + 1e-9,
              f"page and summary: step time {name} {page[key]} vs {s['step_time_ns'][name]}")
    # The page's overruns are those before the last record's period: the summary may count one more.
    check(0 <= s["overruns"]["total"] - int(page["overruns"]) <= 1,
          f"page and summary: overruns {page['overruns']} vs {s['overruns']['total']}")

    meta, changes, cols, rows = read_log(log)
    check(len(changes) == 1, f"the log's trailer holds the one accepted change ({len(changes)})")
    c = changes[0]
    check(c["plunge"]["to"]["damping"] == damping_after and c["plunge"]["from"]["damping"] == damping_before,
          "the logged change: plunge damping from %g to %g" % (damping_before, damping_after))
    check(c["ramp_s"] == 0.5, "the logged change's ramp")
    check(s.get("live_changes") == changes, "the summary's live_changes equal the log's")
    ti, ci = cols.index("t"), cols.index("live_change")
    first = next(k for k, r in enumerate(rows) if r[ci] == 1)
    check(rows[first][ti] == c["t_s"] and rows[first - 1][ci] == 0,
          f"the log's live_change column switches at the change's time t = {c['t_s']} s")
    # The page's loop time lags the loop by its stream period and the browser's polling.
    check(0 <= c["t_s"] - t_click < 2.0,
          f"the change took effect when the page made it (clicked at t = {t_click} s)")
    t = [r[ti] for r in rows]
    h = [r[cols.index("true_h_m")] for r in rows]
    tc, ts = c["t_s"], s["stop"]["request_s"]
    # 2 s windows: the LCO (about 3 Hz) has settled 2 s after the start and after the ramp.
    before = amplitude(t, h, tc - 2.0, tc)
    after = amplitude(t, h, ts - 2.0, ts)
    print(f"LCO plunge amplitude: {before * 1e3:.2f} mm before, {after * 1e3:.2f} mm after")
    check(math.isfinite(before) and math.isfinite(after) and after < before,
          "more plunge damping: a smaller LCO amplitude")
    # Replay: the same config, scenario, rig and seed in lock-step, taking the logged change at its
    # period and stopping where the operator did, gives the same run, bit for bit (everything but
    # the timing columns).
    replay_log = os.path.join(a.work, "replay.csv")
    run_vsds(a.vsds, "run", "--config", config, "--scenario", scenario_path, "--rig-params",
             rig_path, "--duration", repr(ts), "--replay-changes", log, "--log", replay_log)
    _, replay_changes, replay_cols, replay_rows = read_log(replay_log, raw=True)
    check(replay_changes == changes, "the replay takes the logged change at the same time")
    timing = {"step_ns", "wake_latency_ns", "overruns"}
    _, _, _, raw_rows = read_log(log, raw=True)
    same = replay_cols == cols and len(replay_rows) == len(raw_rows) and all(
        a_ == b_ for ra, rb in zip(raw_rows, replay_rows)
        for name, a_, b_ in zip(cols, ra, rb) if name not in timing)
    check(same, f"the lock-step replay reproduces the real-time run exactly ({len(rows)} rows)")

    # The same page over the finished log (vsds view): the run's final state, its records and its
    # live change.
    view = subprocess.Popen([a.vsds, "view", log, "--monitor", "127.0.0.1:0", "--duration", "120"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = view.stderr.readline()
    m = re.search(r"at (http://\S+/)", line)
    if not m:
        view.kill()
        fail(f"vsds view printed no URL: {line}")
    browser = webdriver.Chrome(service=Service(driver_path), options=opts)
    try:
        browser.get(m.group(1))
        text = lambda id_: browser.find_element(By.ID, id_).text
        WebDriverWait(browser, 60, poll_frequency=0.1).until(
            lambda b: text("finished").startswith("finished log"))
        check(text("mode") == "finished log", "vsds view: the page shows a finished log")
        check(text("state") == s["final_state"], "vsds view: the log's final state")
        check(int(text("records_written")) == s["log"]["records_written"], "vsds view: the records")
        check(abs(float(text("step_p99")) - s["step_time_ns"]["p99"]) <= 0.5 + 1e-9,
              "vsds view: the step-time p99 of the log's records is the summary's")
        shown = text("changes")
        t_shown = float(shown.split("in effect from t = ")[1].split(" ")[0])
        # The page prints 4 significant digits.
        check("#1 " in shown and abs(t_shown - c["t_s"]) <= 5e-4 * c["t_s"],
              f"vsds view: the live change and its time ({shown})")
        shot = os.path.join(a.screenshots, "view_e2e.png")
        browser.save_screenshot(shot)
        print("screenshot:", shot)
    finally:
        browser.quit()
        view.terminate()
        view.wait(timeout=30)
    check(view.returncode == 0, f"vsds view ends cleanly on SIGTERM (exit {view.returncode})")
    print("PASSED")


if __name__ == "__main__":
    main()
