#!/usr/bin/env python3
"""Octave opens every kind of MAT file vsds writes, and its values equal the CSV/JSON counterparts.

Octave is a test-only dependency (build.sh installs it for `bash build.sh test`); without it this
test is skipped (exit 77). What is checked, for files the CLI writes:
  * chirp logs (`vsds chirp --out X.mat`, v5 and v7.3) against the same run written as CSV: every
    sample, printed by Octave with the CSV's own format (%.10g), equals the CSV's text; the units
    and every `# key: value` line equal the CSV's; the v5 and v7.3 files hold the same doubles
    (printed with %.17g, which identifies a double uniquely).
  * a model and a controller config (`vsds export --mat`, v5) against their JSON files: Octave
    walks the struct and prints every leaf (doubles with %.17g, so equal text = equal bits); this
    script walks the JSON with the mapping of src/matfile/mat_writer.h written out independently;
    the two listings must be identical line for line.
  * a run log (`vsds run --log RUN.mat`, always v7.3) against the same lock-step run logged as
    CSV: every column but the two measured timings equals the CSV's to the bit, the metadata the
    CSV's (but the start time); the record count, RUNNING samples, final state and dropped records
    Octave computes from it equal the run's summary.
  * the same exports as v7.3: Octave 7 reads a v7.3 file's numeric arrays and structs but not its
    cell arrays (it warns and leaves them out) and reads char as uint16 codes; the leaves it does
    read must equal the JSON's, and A, B, C, D and every gain must be among them. (The v7.3 file
    itself is compared element by element with the v5 one in matfile_test.)
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys

OCTAVE_DUMP = r"""
function dump(fid, path, v, v73)
  sz = size(v);
  dims = sprintf('%dx%d', sz(1), sz(2));
  if v73 && isa(v, 'uint16')  % Octave 7 reads a v7.3 char array as its UTF-16 codes
    v = char(v);
  end
  if v73 && isa(v, 'uint8') && isscalar(v)  % and a logical as uint8 (vsds writes no uint8 data)
    v = logical(v);
  end
  if v73 && isa(v, 'uint64') && numel(v) == 2
    % An empty array, or a struct without fields, in a v7.3 file is its dims with the
    % MATLAB_empty attribute, which Octave 7 does not interpret (vsds writes no uint64 data).
    if prod(v) == 0
      v = zeros(v(1), v(2));
    else
      v = struct();
    end
    sz = size(v);
    dims = sprintf('%dx%d', sz(1), sz(2));
  end
  if isstruct(v)
    f = fieldnames(v);
    fprintf(fid, '%s|struct|%s|%s\n', path, dims, strjoin(f', ','));
    for k = 1:numel(f)
      dump(fid, [path '.' f{k}], v.(f{k}), v73);
    end
  elseif iscell(v)
    fprintf(fid, '%s|cell|%s|\n', path, dims);
    for k = 1:numel(v)
      dump(fid, sprintf('%s{%d}', path, k), v{k}, v73);
    end
  elseif ischar(v)
    fprintf(fid, '%s|char|%s|%s\n', path, dims, v);
  elseif islogical(v)
    fprintf(fid, '%s|logical|%s|%s\n', path, dims, strtrim(sprintf('%d ', v(:))));
  else
    fprintf(fid, '%s|%s|%s|%s\n', path, class(v), dims, lower(strtrim(sprintf('%.17g ', v(:)))));
  end
end
"""


def fmt17(x):
    return ("%.17g" % x).lower()


def json_lines(path, v, out):
    """The listing Octave's dump() prints for the MAT struct vsds writes from JSON value v."""
    def is_num(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    def num(x):
        return float("nan") if x is None else float(x)

    if isinstance(v, dict):
        keys = sorted(v)
        out.append("%s|struct|1x1|%s" % (path, ",".join(keys)))
        for k in keys:
            json_lines(path + "." + k, v[k], out)
    elif isinstance(v, bool):
        out.append("%s|logical|1x1|%d" % (path, int(v)))
    elif is_num(v):
        out.append("%s|double|1x1|%s" % (path, fmt17(float(v))))
    elif v is None:
        out.append("%s|double|0x0|" % path)
    elif isinstance(v, str):
        n = len(v.encode("utf-16-le")) // 2
        out.append("%s|char|%s|%s" % (path, "1x%d" % n if n else "0x0", v))
    elif isinstance(v, list):
        if not v:
            out.append("%s|double|0x0|" % path)
            return
        rows_ok = all(isinstance(r, list) and r and len(r) == len(v[0]) and
                      all(is_num(x) or x is None for x in r) and any(is_num(x) for x in r)
                      for r in v)
        if rows_ok:
            vals = [fmt17(num(v[i][k])) for k in range(len(v[0])) for i in range(len(v))]
            out.append("%s|double|%dx%d|%s" % (path, len(v), len(v[0]), " ".join(vals)))
        elif all(is_num(x) or x is None for x in v) and any(is_num(x) for x in v):
            out.append("%s|double|%dx1|%s" % (path, len(v), " ".join(fmt17(num(x)) for x in v)))
        else:
            out.append("%s|cell|%dx1|" % (path, len(v)))
            for k, x in enumerate(v):
                json_lines("%s{%d}" % (path, k + 1), x, out)
    else:
        raise TypeError(path)


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit("FAILED (%d): %s\n%s%s" % (r.returncode, " ".join(cmd), r.stdout, r.stderr))
    return r


def octave_dump(work, mat, var, v73):
    """Octave's listing of variable `var` of `mat` (all variables when var is None)."""
    out = os.path.join(work, os.path.basename(mat) + ".dump")
    script = os.path.join(work, "dump_%s.m" % os.path.basename(mat).replace(".", "_"))
    names = "fieldnames(s)'" if var is None else "{'%s'}" % var
    with open(script, "w") as f:
        f.write("1;\n" + OCTAVE_DUMP + "\n")
        f.write("s = load('%s');\nfid = fopen('%s', 'w');\nn = %s;\n" % (mat, out, names))
        f.write("for k = 1:numel(n)\n  dump(fid, n{k}, s.(n{k}), %s);\nend\nfclose(fid);\n"
                % ("true" if v73 else "false"))
    r = run(["octave", "--no-gui", "--norc", "--quiet", script], cwd=work)
    with open(out, encoding="utf-8") as f:
        return f.read().splitlines(), r.stderr


def read_csv_log(path):
    meta, header, rows = {}, None, []
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("#"):
                body = line[1:].strip()
                if ":" in body:
                    k, _, val = body.partition(":")
                    if k.strip() and all(c.isalnum() or c in "_.-" for c in k.strip()):
                        meta[k.strip()] = val.strip()
                continue
            if header is None:
                header = line.split(",")
            else:
                rows.append(line.split(","))
    return meta, header, rows


def check_chirp(work, vsds, failures):
    common = ["chirp", "--rig", "sim", "--dof", "pitch", "--duration", "1", "--seed", "3"]
    csv = os.path.join(work, "chirp.csv")
    run([vsds] + common + ["--out", csv])
    meta, header, rows = read_csv_log(csv)
    units = {"t": "s", "u": "V", "y": "N*m", "y_true": "N*m"}
    listings = {}
    for version in ("5", "7.3"):
        mat = os.path.join(work, "chirp_v%s.mat" % version)
        run([vsds] + common + ["--out", mat, "--mat-version", version])
        # Octave prints each column with the CSV's format; compared as text.
        script = os.path.join(work, "cols_%s.m" % version.replace(".", "_"))
        cols = os.path.join(work, "cols_%s.txt" % version.replace(".", "_"))
        with open(script, "w") as f:
            f.write("s = load('%s');\nfid = fopen('%s', 'w');\n" % (mat, cols))
            for name in header:
                f.write("fprintf(fid, '%%s\\n', strtrim(sprintf('%%.10g,', s.%s)));\n" % name)
            f.write("fclose(fid);\n")
        run(["octave", "--no-gui", "--norc", "--quiet", script], cwd=work)
        with open(cols) as f:
            got = [line.rstrip(",\n").split(",") for line in f]
        for c, name in enumerate(header):
            want = [r[c] for r in rows]
            if got[c] != want:
                bad = next(i for i in range(min(len(want), len(got[c])))
                           if got[c][i] != want[i]) if len(got[c]) == len(want) else -1
                failures.append("chirp v%s: column %s differs from the CSV (first at sample %d)"
                                % (version, name, bad))
        lines, _ = octave_dump(work, mat, None, version == "7.3")
        listings[version] = [l for l in lines if not l.startswith(("units", "metadata"))]
        want_meta = []
        json_lines("units", units, want_meta)
        json_lines("metadata", meta, want_meta)
        got_meta = [l for l in lines if l.startswith(("units", "metadata"))]
        if sorted(got_meta) != sorted(want_meta):  # HDF5 lists variables alphabetically
            failures.append("chirp v%s: units/metadata differ from the CSV's:\n  %s\n  vs\n  %s"
                            % (version, "\n  ".join(got_meta), "\n  ".join(want_meta)))
    if listings["5"] != listings["7.3"]:
        failures.append("chirp: the v5 and v7.3 files hold different doubles (%%.17g)")
    return len(rows)


# Measured wall-clock times: they differ between two runs of the same simulation.
TIMING_COLUMNS = ("step_ns", "wake_latency_ns")


def check_run(work, vsds, source, controller, failures):
    """`vsds run --log RUN.mat` (v7.3) against the same lock-step run logged as CSV (shortest
    round-trip decimals, so equal %.17g text is equal doubles), and numbers of its summary."""
    common = [vsds, "run", "--config", controller, "--scenario",
              os.path.join(source, "data/scenarios/case1.json"), "--duration", "0.3"]
    csv = os.path.join(work, "run.csv")
    mat = os.path.join(work, "run.mat")
    run(common + ["--log", csv, "--summary", os.path.join(work, "run_csv.json")])
    run(common + ["--log", mat, "--summary", os.path.join(work, "run_mat.json")])
    with open(os.path.join(work, "run_mat.json")) as f:
        summary = json.load(f)
    meta, header, rows = read_csv_log(csv)
    lines, _ = octave_dump(work, mat, None, True)
    got = {l.split("|")[0]: l for l in lines}
    for c, name in enumerate(header):
        if name in TIMING_COLUMNS:
            continue
        want = "%s|double|%dx1|%s" % (name, len(rows), " ".join(fmt17(float(r[c])) for r in rows))
        if got.get(name) != want:
            failures.append("run v7.3: column %s differs from the CSV" % name)
    for key, value in meta.items():
        if key != "start_time" and got.get("metadata." + key) != \
                "metadata.%s|char|1x%d|%s" % (key, len(value), value):
            failures.append("run v7.3: metadata %s differs from the CSV's: %s" %
                            (key, got.get("metadata." + key)))
    # Octave reproduces numbers of the run's summary from the MAT log.
    script = os.path.join(work, "run_summary.m")
    out = os.path.join(work, "run_summary.txt")
    with open(script, "w") as f:
        f.write("s = load('%s');\nfid = fopen('%s', 'w');\n" % (mat, out))
        f.write("fprintf(fid, '%d %d %s %s\\n', numel(s.t), sum(s.state == 2), "
                "char(s.metadata.final_state), char(s.metadata.records_dropped));\nfclose(fid);\n")
    run(["octave", "--no-gui", "--norc", "--quiet", script], cwd=work)
    with open(out) as f:
        periods, running, final_state, dropped = f.read().split()
    want = (str(summary["periods"]), str(summary["running_samples"]), summary["final_state"],
            str(summary["log"]["records_dropped"]))
    if (periods, running, final_state, dropped) != want:
        failures.append("run v7.3: Octave's periods, RUNNING samples, final state, dropped %s, "
                        "the summary's %s" % ((periods, running, final_state, dropped), want))
    return len(rows)


def check_json_export(work, vsds, json_path, var, extra, failures):
    with open(json_path) as f:
        doc = json.load(f)
    doc.update(extra)
    want = []
    json_lines(var, doc, want)
    for version in ("5", "7.3"):
        mat = os.path.join(work, "%s_v%s.mat" % (var, version))
        run([vsds, "export", json_path, "--mat", mat, "--mat-version", version])
        got, _ = octave_dump(work, mat, var, version == "7.3")
        if version == "5":
            if got != want:
                diff = [(g, w) for g, w in zip(got, want) if g != w][:3]
                failures.append("%s v5: Octave's listing differs from the JSON (%d vs %d lines; "
                                "first differences %s)" % (var, len(got), len(want), diff))
        else:
            # Octave 7 leaves out the cell arrays of a v7.3 file (so a struct lists fewer
            # fields): every other leaf must be there and equal the JSON's.
            # and an empty value's class (it is read as the empty double).
            leaves = lambda lines: [l.replace("|char|0x0|", "|double|0x0|") for l in lines
                                    if "|struct|" not in l]
            cells = [l.split("|")[0] for l in want if "|cell|" in l]
            under_cell = lambda l: any(l.split("|")[0].startswith(c) for c in cells)
            need = [l for l in leaves(want) if not under_cell(l)]
            have = leaves(got)
            wrong = [g for g in have if g not in set(leaves(want))]
            missing = [l.split("|")[0] for l in need if l not in set(have)]
            if wrong or missing:
                failures.append("%s v7.3: leaves differing from the JSON %s, missing %s"
                                % (var, wrong[:3], missing[:5]))
    return len(want)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vsds", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    if shutil.which("octave") is None:
        print("octave is not installed (test-only dependency): skipping")
        return 77
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    failures = []
    n = check_chirp(a.work, a.vsds, failures)
    # A model per DOF from short chirps, then a controller config from the demo's design.
    for dof in ("plunge", "pitch"):
        log = os.path.join(a.work, dof + ".csv")
        run([a.vsds, "chirp", "--rig", "sim", "--dof", dof, "--duration", "2", "--out", log])
        run([a.vsds, "identify", "--log", log, "--order", "2", "--name", dof,
             "--out", os.path.join(a.work, dof + ".json")])
    with open(os.path.join(a.source, "data/designs/tuned.json")) as f:
        design = json.load(f)
    for dof in design["dofs"].values():
        dof["model"] = os.path.basename(dof["model"])
    with open(os.path.join(a.work, "design.json"), "w") as f:
        json.dump(design, f)
    controller = os.path.join(a.work, "controller.json")
    run([a.vsds, "synthesize", "--design", os.path.join(a.work, "design.json"), "--out", controller])
    model = os.path.join(a.work, "plunge.json")
    with open(model) as f:
        m = json.load(f)
    ts = m.get("sample_time_s", 0.0) if m["time_domain"] == "discrete" else 0.0
    nm = check_json_export(a.work, a.vsds, model, "model", {"Ts": ts}, failures)
    nc = check_json_export(a.work, a.vsds, controller, "controller", {}, failures)
    nr = check_run(a.work, a.vsds, a.source, controller, failures)
    for f in failures:
        print("FAIL:", f)
    if failures:
        return 1
    print("Octave read the chirp log (%d samples x 4 signals, v5 and v7.3), the model (%d leaves) "
          "the controller config (%d leaves) as their CSV/JSON, and the run log (%d records, v7.3) as "
          "its CSV and summary" % (n, nm, nc, nr))
    return 0


if __name__ == "__main__":
    sys.exit(main())
