#pragma once
// Incremental-encoder model: what the controller reads of the true positions q = [h, α].
#include <Eigen/Dense>
#include <cstdint>
#include <random>
#include <string>

namespace vsds::observer_tuning {

inline constexpr double kPi = 3.14159265358979323846;

struct EncoderOptions {
  // Counts per motor revolution after quadrature decoding (system.md: 10 000 on each motor).
  double counts_per_rev = 10000;
  // Plunge travel per motor revolution: 132 mm pulley pitch circle times the 44/14 speed-up.
  double plunge_m_per_motor_rev = 0.132 * 44.0 / 14.0;
  // Pitch rotation per motor revolution: the pitch motor sits on the shaft (no reduction).
  double pitch_rad_per_motor_rev = 2.0 * kPi;
  // Standard deviation (in counts) of Gaussian noise added to the true position before
  // quantization (vibration, electrical noise on the edges). 0: pure quantization.
  double position_noise_counts = 0.0;

  bool IsValid(std::string* error) const;
  // Position per count, [m, rad].
  Eigen::Vector2d resolution() const;
};

// Quantizes to the nearest count (an incremental encoder's count times the resolution, read at the
// centre of the count cell, so the reading has no half-count bias).
class EncoderModel {
 public:
  EncoderModel(const EncoderOptions& options, uint64_t seed);
  Eigen::Vector2d Measure(const Eigen::Vector2d& q);
  // Measurement with extra noise of `extra_noise_counts` (std, counts) on top of the configured
  // one.
  Eigen::Vector2d Measure(const Eigen::Vector2d& q, double extra_noise_counts);
  const Eigen::Vector2d& resolution() const { return resolution_; }

 private:
  EncoderOptions options_;
  Eigen::Vector2d resolution_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace vsds::observer_tuning
