#pragma once
// The flags of `vsds identify`, shared by the CLI (cmd_identify.cc) and the Python module
// (python/, vsds.identify): one parser, so the module takes the CLI's options with the CLI's
// checks and messages and gives the CLI's model to the last bit.
#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <limits>
#include <string>
#include <vector>

#include "identify/identify.h"
#include "identify/types.h"
#include "ingest/log.h"

namespace vsds::cli {

// The flags: the library's option structs bound directly where a flag is one option (enums
// through the name tables of identify/types.h), strings only where a flag carries two kinds of
// value (--order N|auto, --input-delay S|auto).
struct IdentifyArgs {
  std::vector<std::string> logs, validate;
  // One entry per channel; one input and one output = the SISO path.
  std::vector<std::string> inputs{"u"}, outputs{"y"};
  ingest::LogSelection selection;
  identify::IdentifyOptions options;
  std::string order = "2";
  std::string out;
  bool verbose = false;
  double validate_start_s = std::numeric_limits<double>::quiet_NaN();
  double validate_end_s = std::numeric_limits<double>::quiet_NaN();
  // One unit for every channel, or one per channel.
  std::vector<std::string> input_units{"V"}, output_units{""};
  bool no_refine = false;
  bool single_start = false;
  bool multi_start = false;
  std::string input_delay = "0";
};

// Adds every flag of `vsds identify` to `sub`, bound to `*args`. `out_required`: --log and --out
// are required (the CLI) or optional (the module may pass array logs, returns the model and saves
// it only when --out is given).
void AddIdentifyFlags(CLI::App* sub, IdentifyArgs* args, bool out_required);

// A log given as arrays instead of a file (the Python module's NumPy input): the flags'
// preprocessing (detrend, decimation, window) applies to it as to a loaded file.
struct ArrayLog {
  std::string label;
  Eigen::VectorXd u, y;
  double sample_time_s = 0.0;
};

// Loads the logs, identifies and saves the model when --out was given (the CLI's Run). The array
// logs (SISO only) come after the --log / --validate files.
identify::IdentifyResult RunIdentify(const IdentifyArgs& args,
                                     const std::vector<ArrayLog>& logs = {},
                                     const std::vector<ArrayLog>& validation = {});

// Both in one: parses `flags` (what follows `vsds identify` on a command line) and identifies.
// A flag the CLI refuses is an InputError with CLI11's message; `*out` gets the --out path (""
// when none was given).
identify::IdentifyResult IdentifyWithFlags(const std::vector<std::string>& flags, std::string* out,
                                           const std::vector<ArrayLog>& logs = {},
                                           const std::vector<ArrayLog>& validation = {});

}  // namespace vsds::cli
