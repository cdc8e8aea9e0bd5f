#pragma once
// `vsds export --mat`: a model (vsds.model/1) or a controller config (vsds.controller/1) as a MAT
// struct (src/matfile/mat_writer.h for the mapping). The file is first loaded with its own loader
// (a model is validated, a config's content hash checked), so only a file vsds would accept is
// exported; the struct then holds the file's own values, bit for bit.
//   model:      variable `model`: name, time_domain, input/output names and units, A, B, C, D,
//               input_delay_s when nonzero, fit, identification; plus Ts, MATLAB's sample time
//               convention (0 for a continuous model, sample_time_s for a discrete one), so that
//               ss(m.A, m.B, m.C, m.D, m.Ts) is the model.
//   controller: variable `controller`: every key of the config, each gain under its name
//               (controller.dofs.plunge.discrete.Kx, ...).
#include <string>

#include "matfile/mat_writer.h"

namespace vsds::matfile {

struct ExportResult {
  std::string kind;      // "model" or "controller" (the variable written)
  std::string format;    // the file's "format"
  std::string variable;  // = kind
};

// Throws InputError for a file of another format (naming the formats accepted) or one its loader
// refuses.
ExportResult ExportToMat(const std::string& in_path, const std::string& out_path,
                         MatVersion version);

}  // namespace vsds::matfile
