#pragma once
// Ingestion of identification logs (chirp experiments): one input u and one output y, uniformly
// sampled. Formats (../shared/spec/interfaces.md, "Logs"):
//   * CSV with a header row (columns selected by name); lines starting with '#' are metadata
//     ("# key: value") or comments.
//   * Headerless whitespace-separated numeric text (.dat, the classic identification datasets):
//     columns selected by 1-based index, sample time given by LogSelection::sample_time_s.
//   * MATLAB .mat v5 and v7.3 (through libmatio): either top-level vectors named like the signals,
//     or the dSPACE ControlDesk export layout (one struct with X(1).Data = time and
//     Y(k).Name / Y(k).Data = signals).
// Every defect of the file (NaN/Inf, non-numeric cell, ragged row, unknown column, non-increasing
// or non-uniform time, too few samples) throws vsds::InputError with one line naming the file and
// the line (text formats) or the signal (.mat) and what was expected.
#include <Eigen/Dense>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace vsds::ingest {

enum class Detrend { kNone, kMean, kLinear };
const char* DetrendName(Detrend d);  // "none" / "mean" / "linear"

struct LogSelection {
  // Input (drive voltage) column: a name (CSV, .mat) or a 1-based index (headerless text). On a
  // headerless file the default names "u" and "y" mean columns 1 and 2, the DaISy convention.
  std::string input = "u";
  // Output (measured force/torque) column, same rules as `input`.
  std::string output = "y";
  // Time column (seconds). A headerless file has none unless an index is given here; a .mat file
  // in the dSPACE layout always takes X(1).Data.
  std::string time = "t";
  // Sample time in seconds. Required when the file has no time column; when both are present they
  // must agree within `sampling_tolerance` (a mismatch means one of them is wrong). 0 = not given.
  double sample_time_s = 0.0;
  // Largest accepted |t_k - (t_0 + k Ts)| in units of Ts. 2 % of a sample tolerates timestamps
  // printed with a few significant digits too many or too few and loop jitter, but refuses a log
  // with dropped or duplicated samples (a full sample of deviation), which would bias the fit.
  double sampling_tolerance = 0.02;
  // Fewest samples accepted (after windowing and decimation): below this no model of any order
  // can be estimated and validated.
  int min_samples = 16;
  // Offset/trend removed from u and y. Mean by default: the drive model is linear about the
  // operating point, and the DaISy baselines are computed on mean-removed data.
  Detrend detrend = Detrend::kMean;
  // Keep every `decimation`-th sample after a zero-phase anti-aliasing low-pass (windowed-sinc FIR
  // with cutoff at 80 % of the new Nyquist frequency). 1 = no decimation.
  int decimation = 1;
  // Time window [window_start_s, window_end_s] in the log's time (t column, or k·Ts from 0).
  // NaN = open end.
  double window_start_s = std::numeric_limits<double>::quiet_NaN();
  double window_end_s = std::numeric_limits<double>::quiet_NaN();
  // Deadline of a .mat file that is not MATLAB v5 (a v7.3 file, read by libhdf5 in a child
  // process, since libhdf5 can loop on a damaged file): 0 = 30 s plus 1 s per 2 MB of file.
  double mat73_time_limit_s = 0.0;

  bool IsValid(std::string* error) const;
};

// One experiment: input and output sampled at sample_time_s, preprocessed as selected.
struct Log {
  std::string source;  // file path (or a label for logs built in memory)
  std::string format;  // "csv", "text", "mat-v5", "mat-v7.3" (+ " dSPACE" for that layout)
  std::string input_name = "u";
  std::string output_name = "y";
  double sample_time_s = 0.0;
  double start_time_s = 0.0;  // time of the first sample kept
  Eigen::VectorXd u, y;
  // Worst deviation of the time stamps from the uniform grid, in samples (0 without time column).
  double worst_sampling_deviation = 0.0;
  // What preprocessing removed: offsets (and slopes per second for a linear detrend).
  double input_offset = 0.0, output_offset = 0.0, input_slope = 0.0, output_slope = 0.0;
  Detrend detrend = Detrend::kNone;
  int decimation = 1;
  int raw_samples = 0;                          // samples in the file before windowing/decimation
  std::map<std::string, std::string> metadata;  // "# key: value" lines of a CSV log

  int num_samples() const { return static_cast<int>(u.size()); }
};

// Named columns of a log as they are in the file, read in one pass (a text log) with LoadLog's
// checks: metadata, header, rows of the header's width, numbers in the named cells (NaN allowed
// in a text log: a run log's truth columns on a real rig; a MAT file's variables must be finite),
// and the sample time from the time column `selection.time` (uniform within its tolerance) or
// `selection.sample_time_s`. No windowing, decimation or detrending; `selection.input`/`output`
// are not used. `optional_names` (text logs only) are loaded when the header has them.
struct LogTable {
  std::string source, format;
  double sample_time_s = 0.0;
  std::map<std::string, std::string> metadata;
  // "# key: value" lines after the rows, in order, a key possibly more than once: a run log's
  // final state and its live changes (text logs; a MAT log's trailer is in `metadata`).
  std::vector<std::pair<std::string, std::string>> trailer;
  std::map<std::string, std::vector<double>> columns;  // every name asked for (and found)
  const std::vector<double>& at(const std::string& name) const;
  bool has(const std::string& name) const { return columns.count(name) > 0; }
};
LogTable LoadLogColumns(const std::string& path, const std::vector<std::string>& names,
                        const LogSelection& selection = LogSelection(),
                        const std::vector<std::string>& optional_names = {});

// Loads and preprocesses a log. Format by extension: .csv → CSV, .mat → MATLAB, anything else is
// text whose first data line decides: numeric → headerless, otherwise a header row.
Log LoadLog(const std::string& path, const LogSelection& selection);

// A log from signals already in memory (the demo and tests use it); applies the preprocessing of
// `selection` (detrend, decimation, window). Throws InputError on non-finite or short signals.
Log MakeLog(const std::string& label, const Eigen::VectorXd& u, const Eigen::VectorXd& y,
            double sample_time_s, const LogSelection& selection = LogSelection());

// Zero-phase anti-aliased decimation by `factor` (the filter of LogSelection::decimation).
Eigen::VectorXd Decimate(const Eigen::VectorXd& x, int factor);

}  // namespace vsds::ingest
