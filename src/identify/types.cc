#include "identify/types.h"

namespace vsds::identify {

const char* ShootingToString(Shooting s) {
  switch (s) {
    case Shooting::kAuto:
      return "auto";
    case Shooting::kSingle:
      return "single";
    case Shooting::kMultiple:
      return "multiple";
  }
  return "?";
}

bool StringToShooting(const std::string& name, Shooting* s) {
  return StringToEnum(name, kShootings, ShootingToString, s);
}

const char* RobustLossToString(RobustLoss l) {
  switch (l) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

bool StringToRobustLoss(const std::string& name, RobustLoss* l) {
  return StringToEnum(name, kRobustLosses, RobustLossToString, l);
}

const char* NoiseModelToString(NoiseModel m) {
  switch (m) {
    case NoiseModel::kOutputError:
      return "output-error";
    case NoiseModel::kInnovations:
      return "innovations";
  }
  return "?";
}

bool StringToNoiseModel(const std::string& name, NoiseModel* m) {
  return StringToEnum(name, kNoiseModels, NoiseModelToString, m);
}

bool StringToTimeDomain(const std::string& name, TimeDomain* d) {
  return StringToEnum(name, kTimeDomains, TimeDomainName, d);
}

bool StringToDetrend(const std::string& name, ingest::Detrend* d) {
  return StringToEnum(name, kDetrends, ingest::DetrendName, d);
}

}  // namespace vsds::identify
