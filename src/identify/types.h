#pragma once
// The identification stage's modes as enums, each with a name/parse pair (the shape of Ceres'
// types.h: XToString / StringToX), and the table of all values that help texts and the CLI's
// transformers are built from, so a mode's spelling lives in exactly one place.
#include <array>
#include <string>

#include "common/enum_names.h"
#include "common/state_space.h"
#include "ingest/log.h"

namespace vsds::identify {

// Largest model order identification supports (the refinement's jets are sized for it).
constexpr int kMaxOrder = 8;

// How the output-error refinement simulates a long record (identify/refine_types.h RefineOptions).
enum class Shooting { kAuto, kSingle, kMultiple };
constexpr std::array<Shooting, 3> kShootings{Shooting::kAuto, Shooting::kSingle,
                                             Shooting::kMultiple};
const char* ShootingToString(Shooting s);  // "auto" / "single" / "multiple"
bool StringToShooting(const std::string& name, Shooting* s);

// Loss applied to each output residual of the refinement (Ceres' loss functions, per sample).
enum class RobustLoss { kNone, kHuber, kCauchy };
constexpr std::array<RobustLoss, 3> kRobustLosses{RobustLoss::kNone, RobustLoss::kHuber,
                                                  RobustLoss::kCauchy};
const char* RobustLossToString(RobustLoss l);  // "none" / "huber" / "cauchy"
bool StringToRobustLoss(const std::string& name, RobustLoss* l);

// The noise model of the refinement. kOutputError: ŷ is simulated from the input alone and the
// residual is the whole disturbance (the default: a simulation model for synthesis).
// kInnovations: prediction error, the innovations form x⁺ = A x + B u + K e, y = C x + D u + e
// with the Kalman gain K estimated jointly, ŷ the one-step-ahead prediction (consistent for
// closed-loop data and coloured noise, where output error is biased).
enum class NoiseModel { kOutputError, kInnovations };
constexpr std::array<NoiseModel, 2> kNoiseModels{NoiseModel::kOutputError,
                                                 NoiseModel::kInnovations};
const char* NoiseModelToString(NoiseModel m);  // "output-error" / "innovations"
bool StringToNoiseModel(const std::string& name, NoiseModel* m);

// The parse halves of the names common/state_space.h (TimeDomainName) and ingest/log.h
// (DetrendName) define; they loop over those names, so the spelling stays theirs.
constexpr std::array<TimeDomain, 2> kTimeDomains{TimeDomain::kContinuous, TimeDomain::kDiscrete};
bool StringToTimeDomain(const std::string& name, TimeDomain* d);
constexpr std::array<ingest::Detrend, 3> kDetrends{ingest::Detrend::kNone, ingest::Detrend::kMean,
                                                   ingest::Detrend::kLinear};
bool StringToDetrend(const std::string& name, ingest::Detrend* d);

// The table helpers (StringToEnum, EnumNameList, EnumNameMap) are common/enum_names.h's.
using vsds::EnumNameList;
using vsds::EnumNameMap;
using vsds::StringToEnum;

}  // namespace vsds::identify
