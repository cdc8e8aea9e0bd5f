#pragma once
// The JSON form of the identification report (internal: the only place that writes it). The
// model file (vsds.model/1, common/state_space.h) carries it in its free-form "fit" and
// "identification" blocks; nothing reads those back, so there is a writer and no reader.
#include "common/json_io.h"
#include "common/state_space_json.h"
#include "identify/identify.h"

namespace vsds::identify {

// The model file's "fit" block: estimation and validation fit percent (per output for MIMO).
Json FitJson(const IdentifySummary& summary);
// The model file's "identification" block: method, subspace step, refinement, poles, delay,
// residual tests, frequency response, order table, outliers, warnings, timings, and the data and
// options used.
Json IdentificationJson(const IdentifySummary& summary);
// Both blocks into the model.
void AttachReport(const IdentifySummary& summary, StateSpaceModel* model);

}  // namespace vsds::identify
