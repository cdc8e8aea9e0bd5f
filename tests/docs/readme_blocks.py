#!/usr/bin/env python3
"""Keeps the numbers in the READMEs generated (issue 14). Python 3 standard library only.

    python3 tests/docs/readme_blocks.py check  [--build-dir build]   (CTest runs this)
    python3 tests/docs/readme_blocks.py update [--build-dir build]

A README embeds a generated file between

    <!-- BEGIN generated: reports/bench/synthesis.md -->
    ...
    <!-- END generated -->

(a path relative to the repository; `<build>/` names the build directory, where configuring writes
stage_graph.md). `update` renders the demo tables from reports/demo/results.json into
reports/demo_tables/, re-renders reports/bench/*.md from their .json, and copies every file into
the blocks that embed it. `check` recomputes nothing expensive and fails when
  - an embedded block differs from its file, or the file is missing;
  - a relative link of a README points at nothing;
  - reports/demo_tables/*.md is not what reports/demo/results.json renders to, or
    reports/bench/<stage>.md is not what its .json renders to (tests/bench/make_tables.py);
  - README prose (outside generated blocks, code and links) holds a number with a unit that looks
    like a measurement. Parameters and design inputs that must stay in prose are listed in
    tests/docs/prose_allowlist.txt; a table of inputs is marked by a `<!-- parameters: why -->`
    line right above it.
"""

import argparse
import glob
import importlib.util
import json
import os
import re
import sys

SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The tree whose READMEs are checked: this checkout, or another one (the script's own test).
ROOT = os.environ.get("VSDS_DOCS_ROOT") or SOURCE_ROOT
ALLOWLIST = os.path.join(ROOT, "tests", "docs", "prose_allowlist.txt")
ALLOWLIST_NAME = "tests/docs/prose_allowlist.txt"
DEMO_RESULTS = os.path.join(ROOT, "reports", "demo", "results.json")
DEMO_TABLES = os.path.join(ROOT, "reports", "demo_tables")
BENCH_DIR = os.path.join(ROOT, "reports", "bench")

BEGIN = re.compile(r"^<!-- BEGIN generated: (\S+)(?: [^>]*)? -->\s*$")
END = re.compile(r"^<!-- END generated -->\s*$")
# Blocks another tool writes into the README (tests/bench/peers/run_peers.py), stamped there.
OTHER_BEGIN = re.compile(r"^<!-- [\w-]+:begin\b.*-->\s*$")
OTHER_END = re.compile(r"^<!-- [\w-]+:end\b.*-->\s*$")


def readmes():
    files = ["README.md"] + sorted(glob.glob("src/*/README.md", root_dir=ROOT)) + \
        sorted(glob.glob("data/*/README.md", root_dir=ROOT))
    return [f for f in files if os.path.exists(os.path.join(ROOT, f))]


def resolve(path, build_dir):
    if path.startswith("<build>/"):
        return os.path.join(build_dir, path[len("<build>/"):]) if build_dir else None
    return os.path.join(ROOT, path)


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


# ---- Rendering the demo tables from results.json. ----

def _num(x, digits):
    return f"{x:.{digits}f}".replace("-", "−")


class Results:
    """results.json with lookups that fail loudly: a missing key is an error, never "nan"."""

    def __init__(self, path):
        self.path = path
        self.data = json.loads(read(path))

    def get(self, *keys):
        node = self.data
        for i, k in enumerate(keys):
            try:
                node = node[k]
            except (KeyError, IndexError, TypeError):
                where = ".".join(str(x) for x in keys[:i + 1])
                raise SystemExit(f"{os.path.relpath(self.path, ROOT)}: key '{where}' missing "
                                 "(the demo tables need it; tests/docs/readme_blocks.py)")
        return node


DOF_UNITS = {"plunge": "N/V", "pitch": "N·m/V"}
RIG_NAMES = {"ideal": "ideal springs", "uie-lqg": "UIE-LQG", "lqg": "standard LQG",
             "uie-lqg-fidelity": "UIE-LQG, fidelity design"}


def demo_identification(r):
    rows = ["| DOF | fit estimation / validation (ceiling: rig's own model) [%] | poles identified / "
            "rig's drive model (worst pole error) | DC gain identified / true | input delay "
            "identified ± std / rig's [ms] |", "|---|---|---|---|---|"]
    for dof in ("plunge", "pitch"):
        i = lambda *k: r.get("identification", dof, *k)  # noqa: E731
        ceiling = r.get("chirp", dof, "validation", "true_drive_model_fit_percent")
        p, t = i("poles", 0), i("true_poles", 0)
        rows.append(
            f"| {dof} | {_num(i('estimation_percent'), 2)} / {_num(i('validation_percent'), 2)} "
            f"({_num(ceiling, 2)}) | {_num(p['natural_frequency_hz'], 1)} Hz ζ "
            f"{_num(p['damping_ratio'], 3)} / {_num(t['natural_frequency_hz'], 1)} Hz ζ "
            f"{_num(t['damping_ratio'], 3)} ({_num(100 * i('pole_relative_error'), 2)} %) | "
            f"{i('dc_gain'):.4g} / {i('true_dc_gain'):.4g} {DOF_UNITS[dof]} | "
            f"{_num(1e3 * i('input_delay_s'), 4)} ± {_num(1e3 * i('input_delay_std_s'), 4)} / "
            f"{_num(1e3 * i('true_input_delay_s'), 4)} |")
    return rows


def demo_meso(r):
    rows = ["| observer | parameters | mean relative RMS velocity error, validation / tuning "
            "motions [%] | worst phase lag at 2-3 Hz [deg] | standstill noise plunge [counts/s] |",
            "|---|---|---|---|---|"]
    for c in r.get("meso", "comparison"):
        rows.append(f"| {c['observer']} | {c['description']} | "
                    f"{_num(c['validation_objective_percent'], 2)} / "
                    f"{_num(c['tuning_objective_percent'], 2)} | {_num(c['max_phase_lag_deg'], 2)} "
                    f"| {_num(c['standstill']['plunge']['rms_counts_per_s'], 1)} |")
    return rows


def demo_synthesis(r):
    rows = ["| DOF | sampled-loop spectral radius | gain / phase margin [dB / deg] | force-loop "
            "bandwidth [Hz] | force-loop phase lag 2 / 3 Hz [deg] |", "|---|---|---|---|---|"]
    for dof in ("plunge", "pitch"):
        s = lambda k: r.get("synthesis", dof, k)  # noqa: E731
        rows.append(f"| {dof} | {s('spectral_radius'):.6f} | {_num(s('gain_margin_db'), 1)} / "
                    f"{_num(s('phase_margin_deg'), 1)} | {s('bandwidth_hz'):.0f} | "
                    f"{_num(s('force_loop_phase_lag_2hz_deg'), 2)} / "
                    f"{_num(s('force_loop_phase_lag_3hz_deg'), 2)} |")
    return rows


def demo_runs(r):
    rows = ["| case | rig | LCO | h amplitude [mm] | α amplitude [deg] | frequency [Hz] | "
            "α amplitude / ideal | tracking NRMSE plunge / pitch [%] | phase lag plunge / pitch "
            "[deg] |", "|---|---|---|---|---|---|---|---|---|"]
    for si, _ in enumerate(r.get("scenarios")):
        name = r.get("scenarios", si, "name")
        ideal_alpha = r.get("scenarios", si, "runs", "ideal", "flutter", "alpha_amplitude_rad")
        for rig in ("ideal", "uie-lqg", "lqg", "uie-lqg-fidelity"):
            g = lambda *k: r.get("scenarios", si, "runs", rig, *k)  # noqa: E731
            alpha = g("flutter", "alpha_amplitude_rad")
            if rig == "ideal":
                tracking = lag = "-"
            else:
                tracking = " / ".join(_num(g("tracking_nrmse_percent", d), 1)
                                      for d in ("plunge", "pitch"))
                lag = " / ".join(_num(g("phase_lag_deg", d), 1) for d in ("plunge", "pitch"))
            rows.append(f"| {name} | {RIG_NAMES[rig]} | {'yes' if g('flutter', 'lco') else 'no'} | "
                        f"{_num(1e3 * g('flutter', 'h_amplitude_m'), 1)} | "
                        f"{_num(alpha * 180 / 3.141592653589793, 2)} | "
                        f"{_num(g('flutter', 'frequency_hz'), 2)} | "
                        f"{_num(alpha / ideal_alpha, 3)} | {tracking} | {lag} |")
    return rows


def demo_flutter(r):
    rows = ["| case | scenario airspeed [m/s] | linear flutter boundary [m/s] | flutter frequency "
            "[Hz] | scenario above the boundary | divergence below the sweep's top speed |",
            "|---|---|---|---|---|---|"]
    for si, _ in enumerate(r.get("scenarios")):
        f = lambda k: r.get("scenarios", si, "flutter", k)  # noqa: E731
        u = r.get("scenarios", si, "airspeed_mps")
        div = f("divergence_speed_mps")
        top = f("speed_range_mps")[1]
        rows.append(f"| {r.get('scenarios', si, 'name')} | {u:g} | {_num(f('flutter_speed_mps'), 3)} "
                    f"| {_num(f('flutter_frequency_hz'), 3)} | "
                    f"{_num(100 * (u / f('flutter_speed_mps') - 1), 1)} % | "
                    f"{'none up to ' + format(top, 'g') + ' m/s' if div is None else _num(div, 2)} |")
    return rows


def demo_realtime(r):
    g = lambda *k: r.get("realtime_run", *k)  # noqa: E731
    o = lambda k: g("overruns", k)  # noqa: E731
    setup = g("realtime_setup")
    return [
        "| run | periods | overruns (longest run) | worst overrun [ms] | step time p50 / p99 [µs] | "
        "control time p50 / p99 [µs] | wake-up latency p50 / p99 / max [µs] | SCHED_FIFO / mlockall |",
        "|---|---|---|---|---|---|---|---|",
        f"| {g('scenario')}, {g('controller')}, {g('duration_s'):g} s `--realtime` | {g('periods')} "
        f"| {o('total')} ({o('longest_consecutive')}) | {_num(o('worst_ns') * 1e-6, 2)} | "
        f"{_num(g('step_time_ns', 'p50') * 1e-3, 2)} / {_num(g('step_time_ns', 'p99') * 1e-3, 2)} | "
        f"{_num(g('control_time_ns', 'p50') * 1e-3, 2)} / "
        f"{_num(g('control_time_ns', 'p99') * 1e-3, 2)} | "
        f"{_num(g('wake_latency_ns', 'p50') * 1e-3, 1)} / "
        f"{_num(g('wake_latency_ns', 'p99') * 1e-3, 1)} / "
        f"{_num(g('wake_latency_ns', 'max') * 1e-3, 0)} | "
        f"{'yes' if setup['fifo_scheduling'] else 'no'} / "
        f"{'yes' if setup['memory_locked'] else 'no'} |",
    ]


def ensemble_ratios(v, i):
    """"f ± se, ζ ± se (n taps)": the tap ensembles' ratio with the standard error propagated as
    campaign::RatioOfEnsembles does (first order, the two means independent)."""
    def ratio(key, se_key, digits):
        q = v[key] / i[key]
        sv, si = v.get(se_key), i.get(se_key)
        if sv is None or si is None:
            return _num(q, digits)
        return f"{_num(q, digits)} ± {_num(abs(q) * ((sv / v[key]) ** 2 + (si / i[key]) ** 2) ** 0.5, digits)}"
    return (f"{ratio('frequency_hz', 'frequency_standard_error_hz', 4)}, "
            f"{ratio('damping_ratio', 'damping_standard_error', 3)} ({v['fitted']} taps)")


def demo_campaign(r):
    """The campaign step (issue 15): onsets, then per scenario the flutter mode's damping at
    0.8x/0.9x the linear onset and the LCO ratios at 1.03-1.3x, UIE-LQG against the ideal springs."""
    def opt(v, digits):
        return "-" if v is None else _num(v, digits)
    def seeds(o, unit, digits):
        """The UIE-LQG onset over seeds / unit: "mean ± se (n seeds)"."""
        m, se = o["mean_mps"], o["standard_error_mps"]
        if m is None:
            return "-"
        spread = "" if se is None else f" ± {_num(se / unit, digits)}"
        return f"{_num(m / unit, digits)}{spread} ({o['found']} seeds)"
    rows = ["| case | linear onset [m/s] | ideal springs: bisection / damping extrapolation [m/s] | "
            "UIE-LQG, first seed: bisection / damping extrapolation [m/s] | UIE-LQG bisection over "
            "seeds: mean ± standard error [m/s] | UIE-LQG onset / ideal: seeds' mean (first seed) |",
            "|---|---|---|---|---|---|"]
    for ci, _ in enumerate(r.get("campaign")):
        c = lambda *k: r.get("campaign", ci, *k)  # noqa: E731
        bi, bv = c("onset", "ideal", "bisection"), c("onset", "uie-lqg", "bisection")
        sv = c("onset", "uie-lqg", "seeds")
        rows.append(f"| {c('name')} | {_num(c('linear_onset_mps'), 3)} | {opt(bi, 3)} / "
                    f"{opt(c('onset', 'ideal', 'extrapolation'), 3)} | {opt(bv, 3)} / "
                    f"{opt(c('onset', 'uie-lqg', 'extrapolation'), 3)} | {seeds(sv, 1.0, 3)} | "
                    f"{'-' if bi is None else seeds(sv, bi, 4)} "
                    f"({'-' if bi is None or bv is None else _num(bv / bi, 4)}) |")
    rows += ["", "| case | × linear onset | flutter-mode ζ ideal / UIE-LQG (ratio) | frequency ideal / "
             "UIE-LQG [Hz] | tap ensemble UIE-LQG ÷ ideal: frequency, ζ (± standard error) | "
             "α amplitude ideal / UIE-LQG / LQG [deg] | α / h / frequency ratio "
             "UIE-LQG ÷ ideal |", "|---|---|---|---|---|---|---|"]
    for ci, _ in enumerate(r.get("campaign")):
        for pi, _ in enumerate(r.get("campaign", ci, "points")):
            p = lambda *k: r.get("campaign", ci, "points", pi, *k)  # noqa: E731
            ideal, vsds, lqg = p("ideal"), p("uie-lqg"), p("lqg")
            zeta = freq = ratios = "-"
            if ideal and vsds and ideal.get("flutter_mode") and vsds.get("flutter_mode"):
                zi = ideal["flutter_mode"]["damping_ratio"]
                zv = vsds["flutter_mode"]["damping_ratio"]
                zeta = f"{_num(zi, 4)} / {_num(zv, 4)} ({_num(zv / zi, 2)})"
                freq = (f"{_num(ideal['flutter_mode']['frequency_hz'], 3)} / "
                        f"{_num(vsds['flutter_mode']['frequency_hz'], 3)}")
            ensemble = "-"
            if ideal and vsds and ideal.get("ensemble") and vsds.get("ensemble"):
                ensemble = ensemble_ratios(vsds["ensemble"], ideal["ensemble"])
            if ideal and vsds and ideal["sustained"]:
                ratios = " / ".join(_num(vsds[k] / ideal[k], 3) for k in
                                    ("alpha_amplitude_rad", "h_amplitude_m", "lco_frequency_hz"))
            amp = " / ".join("-" if x is None else _num(x["alpha_amplitude_rad"] * 180 / 3.141592653589793, 2)
                             for x in (ideal, vsds, lqg))
            rows.append(f"| {r.get('campaign', ci, 'name')} | {p('factor'):g} | {zeta} | {freq} | "
                        f"{ensemble} | {amp} | {ratios} |")
    return rows


def demo_steps(r):
    rows = ["| step | wall time [s] |", "|---|---|"]
    for s in r.get("steps"):
        rows.append(f"| {s['name']} | {_num(s['seconds'], 2)} |")
    rows.append(f"| whole demo | {_num(r.get('total_seconds'), 1)} |")
    return rows


DEMO_RENDERERS = {
    "identification": demo_identification,
    "meso": demo_meso,
    "synthesis": demo_synthesis,
    "runs": demo_runs,
    "flutter": demo_flutter,
    "realtime": demo_realtime,
    "campaign": demo_campaign,
    "steps": demo_steps,
}


def render_demo_tables():
    """{file name: text} of every demo table, rendered from results.json."""
    r = Results(DEMO_RESULTS)
    stamp = (f"<!-- rendered from reports/demo/results.json (vsds {r.get('vsds_version')}, "
             f"controller {r.get('controller_hash')[:12]}) by tests/docs/readme_blocks.py -->")
    return {f"{name}.md": "\n".join([stamp, ""] + fn(r)) + "\n" for name, fn in DEMO_RENDERERS.items()}


def load_make_tables():
    path = os.path.join(SOURCE_ROOT, "tests", "bench", "make_tables.py")
    spec = importlib.util.spec_from_file_location("make_tables", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def render_bench_tables():
    """{file name: text} of every reports/bench/<stage>.md, rendered from its .json."""
    if not os.path.isdir(BENCH_DIR):
        return {}
    mt = load_make_tables()
    out = {}
    for name in sorted(os.listdir(BENCH_DIR)):
        if name.endswith(".json"):
            stage = name[:-5]
            data = json.loads(read(os.path.join(BENCH_DIR, name)))
            if "context" not in data:
                continue  # not a Google Benchmark record: its script writes its own .md
            out[f"{stage}.md"] = mt.render_table(stage, data, mt.command_text(stage, data))
    return out


# ---- Blocks, links and prose. ----

def parse_blocks(lines, readme):
    """[(begin line index, end line index, path)] of the generated blocks; errors for bad nesting."""
    blocks, errors, open_at = [], [], None
    for n, line in enumerate(lines):
        m = BEGIN.match(line)
        if m:
            if open_at is not None:
                errors.append(f"{readme}:{n + 1}: BEGIN generated inside the block opened at "
                              f"line {open_at[0] + 1}")
            open_at = (n, m.group(1))
        elif END.match(line):
            if open_at is None:
                errors.append(f"{readme}:{n + 1}: END generated without a BEGIN")
            else:
                blocks.append((open_at[0], n, open_at[1]))
                open_at = None
    if open_at is not None:
        errors.append(f"{readme}:{open_at[0] + 1}: BEGIN generated: {open_at[1]} is never closed")
    return blocks, errors


def load_allowlist():
    """({README or '*': [phrase, ...]}, {README: count}) from the allow-list file.

    `FILE | phrase` allows a phrase (FILE may be *); `pending | FILE | N` records a README whose
    hand-copied figures are not yet moved into generated files: the check fails when it holds more
    than N of them (the list only shrinks) or fewer (lower N then)."""
    allowed, pending = {}, {}
    if not os.path.exists(ALLOWLIST):
        return allowed, pending
    name = os.path.relpath(ALLOWLIST, ROOT)
    for n, line in enumerate(read(ALLOWLIST).splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.split(" | ")]
        if parts[0] == "pending" and len(parts) == 3 and parts[2].isdigit():
            pending[parts[1]] = int(parts[2])
        elif len(parts) == 2 and parts[0] != "pending":
            allowed.setdefault(parts[0], []).append(parts[1])
        else:
            raise SystemExit(f"{name}:{n}: '{line}': expected 'FILE | phrase' or "
                             "'pending | FILE | COUNT'")
    return allowed, pending


UNIT = (r"(?:%|ms|µs|us|ns|s|min|Hz|kHz|MHz|mm|cm|m|deg|°|dB|x|×|N/V|N·m/V|N·m|N|m/s|rad/s|"
        r"rad|mV|V|KB|MB|GB|kg|counts/s|counts)")
NUMBER = r"[-−+]?\d+(?:[ ,]\d{3})*(?:\.\d+)?(?:e[-+]?\d+)?"
MEASUREMENT = re.compile(r"(?<![\w.\-/])" + NUMBER + r"(?:\s?(?:/|-|–|to)\s?" + NUMBER + r")*\s?" +
                         UNIT + r"(?![\w/])")
LINK = re.compile(r"\]\(([^)\s]+)\)")
PARAMETERS = re.compile(r"^<!-- parameters: .+ -->\s*$")
DIGITS = re.compile(r"\d+(?:[ ,]\d{3})*(?:\.\d+)?")


def looks_measured(match):
    """A number with a unit reads as a measurement when one of its numbers has two or more
    significant digits (94.8 %, 141 ns, 0.088 rad, 13.983 m/s). Round values (10 kHz, 0.2 s,
    100 ms, 1 %) are how parameters, defaults, thresholds and goals are written; they pass."""
    for number in DIGITS.findall(match.group(0)):
        digits = re.sub(r"[ ,.]", "", number).strip("0")
        if len(digits) >= 2:
            return True
    return False


def prose_text(line):
    """The line without inline code spans and link targets (commands, paths and literals)."""
    line = re.sub(r"`[^`]*`", " ", line)
    return LINK.sub("]", line)


def check(build_dir):
    errors = []
    allowed, pending = load_allowlist()
    # Generated files must be what their sources render to.
    for name, text in (render_demo_tables() if os.path.exists(DEMO_RESULTS) else {}).items():
        path = os.path.join(DEMO_TABLES, name)
        if not os.path.exists(path) or read(path) != text:
            errors.append(f"reports/demo_tables/{name}: not what reports/demo/results.json renders "
                          "to (run: python3 tests/docs/readme_blocks.py update)")
    for name, text in render_bench_tables().items():
        path = os.path.join(BENCH_DIR, name)
        if not os.path.exists(path) or read(path) != text:
            errors.append(f"reports/bench/{name}: not what its .json renders to (run: python3 "
                          "tests/bench/make_tables.py render)")
    for readme in readmes():
        lines = read(os.path.join(ROOT, readme)).splitlines()
        blocks, block_errors = parse_blocks(lines, readme)
        errors += block_errors
        generated = set()
        for begin, end, path in blocks:
            generated.update(range(begin, end + 1))
            full = resolve(path, build_dir)
            if full is None:
                errors.append(f"{readme}:{begin + 1}: {path} needs --build-dir")
            elif not os.path.exists(full):
                errors.append(f"{readme}:{begin + 1}: embeds {path}, which does not exist")
            elif lines[begin + 1:end] != read(full).splitlines():
                errors.append(f"{readme}:{begin + 1}: the block differs from {path} (run: python3 "
                              "tests/docs/readme_blocks.py update --build-dir BUILD)")
        fence, other, parameters = False, False, False
        figures = []
        phrases = allowed.get(readme, []) + allowed.get("*", [])
        for n, line in enumerate(lines):
            for target in LINK.findall(line):
                if re.match(r"^(https?:|mailto:|#)", target):
                    continue
                rel = target.split("#", 1)[0]
                if not os.path.exists(os.path.join(ROOT, os.path.dirname(readme), rel)):
                    errors.append(f"{readme}:{n + 1}: link to {target}, which does not exist")
            if OTHER_BEGIN.match(line):
                other = True
            elif OTHER_END.match(line):
                other = False
            if line.lstrip().startswith("```"):
                fence = not fence
                continue
            # `<!-- parameters: why -->` exempts the table that follows it (inputs, not results).
            if PARAMETERS.match(line):
                parameters = True
            elif parameters and not line.strip() and n > 0 and lines[n - 1].startswith("|"):
                parameters = False
            if fence or other or parameters or n in generated:
                continue
            text = prose_text(line)
            for phrase in phrases:
                text = text.replace(phrase, " ")
            for m in filter(looks_measured, MEASUREMENT.finditer(text)):
                if readme in pending:
                    figures.append(m.group(0))
                    continue
                errors.append(f"{readme}:{n + 1}: '{m.group(0)}' in prose looks measured: take "
                              "it from a generated file, or allow an input in " + ALLOWLIST_NAME)
        if readme in pending:
            errors += check_pending(readme, figures, pending[readme])
    return errors


def check_pending(readme, figures, limit):
    if len(figures) > limit:
        return [f"{readme}: {len(figures)} hand-copied figures in prose, more than the {limit} "
                "it is allowed while pending (tests/docs/prose_allowlist.txt): take new figures "
                "from a generated file"]
    if len(figures) < limit:
        return [f"{readme}: {len(figures)} hand-copied figures left, fewer than the {limit} "
                "recorded: lower its count in tests/docs/prose_allowlist.txt"]
    return []


def update(build_dir):
    write_if_changed = load_make_tables().write_if_changed
    if os.path.exists(DEMO_RESULTS):
        os.makedirs(DEMO_TABLES, exist_ok=True)
    for name, text in (render_demo_tables() if os.path.exists(DEMO_RESULTS) else {}).items():
        write_if_changed(os.path.join(DEMO_TABLES, name), text)
    for name, text in render_bench_tables().items():
        write_if_changed(os.path.join(BENCH_DIR, name), text)
    missing = []
    for readme in readmes():
        path = os.path.join(ROOT, readme)
        lines = read(path).splitlines()
        blocks, errors = parse_blocks(lines, readme)
        if errors:
            raise SystemExit("\n".join(errors))
        for begin, end, src in reversed(blocks):
            full = resolve(src, build_dir)
            if full is None or not os.path.exists(full):
                missing.append(f"{readme}:{begin + 1}: {src} does not exist (block left as it was)")
                continue
            lines[begin + 1:end] = read(full).splitlines()
        write_if_changed(path, "\n".join(lines) + "\n")
    if missing:
        raise SystemExit("\n".join(missing))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=["check", "update"])
    parser.add_argument("--build-dir", default=None,
                        help="the build directory (for <build>/stage_graph.md)")
    args = parser.parse_args()
    build_dir = os.path.abspath(args.build_dir) if args.build_dir else None
    if args.mode == "update":
        update(build_dir)
        return 0
    errors = check(build_dir)
    for e in errors:
        print(e, file=sys.stderr)
    if errors:
        print(f"readme_blocks: {len(errors)} problem(s)", file=sys.stderr)
        return 1
    _, pending = load_allowlist()
    print(f"readme_blocks: {len(readmes())} READMEs: generated blocks current, links resolve, "
          f"no hand-copied measurement in prose outside {len(pending)} pending README(s) "
          "holding their recorded counts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
