#include "common/state_space.h"

#include <algorithm>
#include <cmath>

namespace vsds {

const char* TimeDomainName(TimeDomain d) {
  return d == TimeDomain::kContinuous ? "continuous" : "discrete";
}

bool IsWholeNumberOfSamples(double delay_s, double sample_time_s) {
  const double samples = delay_s / sample_time_s;
  return std::abs(samples - std::round(samples)) <= kWholeSampleTolerance * std::max(1.0, samples);
}

namespace {
std::string Shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}
}  // namespace

std::string StateSpaceModel::Validate() const {
  const Eigen::Index n = A.rows();
  if (n == 0 || A.cols() != n) return "A must be square and non-empty, got " + Shape(A);
  if (B.rows() != n || B.cols() == 0) {
    return "B must have " + std::to_string(n) + " rows (one per state), got " + Shape(B);
  }
  if (C.cols() != n || C.rows() == 0) {
    return "C must have " + std::to_string(n) + " columns (one per state), got " + Shape(C);
  }
  if (D.rows() != C.rows() || D.cols() != B.cols()) {
    return "D must be " + std::to_string(C.rows()) + "x" + std::to_string(B.cols()) +
           " (outputs x inputs), got " + Shape(D);
  }
  if (!inputs.empty() && static_cast<Eigen::Index>(inputs.size()) != B.cols()) {
    return "the input channel list has " + std::to_string(inputs.size()) + " entries for " +
           std::to_string(B.cols()) + " inputs";
  }
  if (!outputs.empty() && static_cast<Eigen::Index>(outputs.size()) != C.rows()) {
    return "the output channel list has " + std::to_string(outputs.size()) + " entries for " +
           std::to_string(C.rows()) + " outputs";
  }
  if (!A.allFinite() || !B.allFinite() || !C.allFinite() || !D.allFinite()) {
    return "matrices must be finite";
  }
  if (time_domain == TimeDomain::kDiscrete &&
      !(sample_time_s > 0.0 && std::isfinite(sample_time_s))) {
    return "a discrete model needs sample_time_s > 0";
  }
  if (!(input_delay_s >= 0.0 && std::isfinite(input_delay_s))) {
    return "input_delay_s must be a finite number >= 0";
  }
  if (time_domain == TimeDomain::kDiscrete && input_delay_s > 0.0 &&
      !IsWholeNumberOfSamples(input_delay_s, sample_time_s)) {
    return "input_delay_s of a discrete model must be a whole number of samples (sample_time_s " +
           std::to_string(sample_time_s) + " s)";
  }
  return "";
}

}  // namespace vsds
