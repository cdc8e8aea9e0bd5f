#pragma once
// UIE-LQG gain synthesis for one DOF (system.md section 5, weight semantics of interfaces.md):
//   u = u_c − d̂_e,  u_c = −K_x x̂ − K_w x_w + K_r r,  ẋ_w = r − y,
//   x̂̇ = A x̂ + B u_c + L (y − C x̂),  d̂_e = d̂_ev + K_d (y − C x̂),  d̂_ev = G_f d̂_e.
// Continuous gains by CARE; discrete gains at rate_hz either by DARE on the ZOH plant augmented
// with the one-sample computation delay ("dare", the default) or by discretizing the continuous
// controller ("zoh" exact for the observer and filter, "tustin" bilinear state transition).
// Every discrete design is checked on the sampled-data loop: ZOH plant + one-sample delay +
// discrete controller (exactly what control::DofController executes).
//
// Input delay (StateSpaceModel::input_delay_s = τ): the continuous design cannot represent a
// dead time, so the continuous gains are designed on the delay-free model (and the continuous
// loop report has no delay). The "dare" design works on the delay-augmented sampled plant
// instead: z = [x; w_1..w_q] with w_j = u[k−j], the exact delayed ZOH of τ plus the one-sample
// computation delay (common/linear_systems.h DelayAugmentedDiscrete), so the LQI, Kalman and
// UIE gains all see the dead time and the estimator predicts through it; the sampled-data loop
// check uses the same plant. "zoh"/"tustin" (the continuous controller discretized) refuse a
// delayed model. DofController runs any state size (fixed at construction).
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/state_space.h"
#include "config/controller_config.h"
#include "config/discretization.h"
#include "riccati/riccati.h"

namespace vsds::synthesis {

// Weights as matrices (scalars expand to s·I). Shapes: p = outputs, m = inputs, n = states.
struct DofWeights {
  Eigen::MatrixXd lqi_output_weight;         // p×p: Q_x = Cᵀ W C
  Eigen::MatrixXd lqi_integral_weight;       // p×p: weight on x_w
  Eigen::MatrixXd lqi_input_weight;          // m×m: R
  Eigen::MatrixXd kalman_process_noise;      // n×n covariance on the state
  Eigen::MatrixXd kalman_measurement_noise;  // p×p
  Eigen::MatrixXd uie_state_weight;          // n×n
  Eigen::MatrixXd uie_output_weight;         // p×p
  double filter_time_constant_s = 0.01;      // τ of G_f(s) = 1/(τ s + 1)

  // Scalar weights (interfaces.md's form) expanded for a model's sizes.
  static DofWeights FromScalars(int n, int m, int p, double output_weight, double integral_weight,
                                double input_weight, double process_noise, double measurement_noise,
                                double uie_state_weight, double uie_output_weight, double tau_s);
  // Empty when consistent with (n, m, p); otherwise what is wrong.
  std::string Validate(int n, int m, int p) const;
};

struct SynthesisOptions {
  double rate_hz = 10000.0;  // loop rate of the discrete controller
  config::Discretization method = config::Discretization::kDare;
  // For every CARE/DARE of the design. Design weights are costs and covariances: an indefinite one
  // is refused (exit 2) rather than solved as an indefinite-weight problem.
  vsds::riccati::RiccatiOptions riccati = [] {
    vsds::riccati::RiccatiOptions o;
    o.require_psd_weights = true;
    return o;
  }();
  // When the sampled loop is unstable, search rates up to this for the lowest stable one.
  double max_search_rate_hz = 2e6;
  // Frequency grid for margins and tracking (log spaced, points per decade).
  int points_per_decade = 400;
  // Band of the disturbance-rejection figure LoopReport::sensitivity_band_max (NaN: none;
  // rejection.h sets it from the design's "disturbance_rejection" block).
  double disturbance_band_hz[2] = {std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN()};

  bool IsValid(std::string* error) const;
};

// Loop figures for one loop (continuous or sampled).
struct LoopReport {
  Eigen::VectorXcd closed_loop_poles;
  double gain_margin_db = std::numeric_limits<double>::infinity();  // at the plant input
  double gain_margin_frequency_hz = std::numeric_limits<double>::quiet_NaN();
  double phase_margin_deg = std::numeric_limits<double>::infinity();
  double crossover_frequency_hz = std::numeric_limits<double>::quiet_NaN();
  double bandwidth_hz = std::numeric_limits<double>::quiet_NaN();  // |T(r→y)| −3 dB
  double phase_lag_2hz_deg = std::numeric_limits<double>::quiet_NaN();
  double phase_lag_3hz_deg = std::numeric_limits<double>::quiet_NaN();
  double magnitude_2hz = std::numeric_limits<double>::quiet_NaN();  // |T(r→y)| at 2 Hz
  double magnitude_3hz = std::numeric_limits<double>::quiet_NaN();
  double dc_gain = std::numeric_limits<double>::quiet_NaN();  // T(r→y) at 0
  // Disturbance rejection: |S| = 1 / |1 + L| of an additive disturbance on the measured force (the
  // rig's own inertia m_r q̈ and friction, system.md section 3: F_s = F_d + m_r q̈ + F_f), which
  // the loop leaves in the force the airfoil feels. |S| at 2 and 3 Hz, its largest value over the
  // design band (disturbance_band_hz; NaN when no band was given) and its peak over all
  // frequencies (M_s: 1/M_s is the distance of L to −1, a robustness figure).
  double sensitivity_2hz = std::numeric_limits<double>::quiet_NaN();
  double sensitivity_3hz = std::numeric_limits<double>::quiet_NaN();
  double sensitivity_band_max = std::numeric_limits<double>::quiet_NaN();
  double sensitivity_peak = std::numeric_limits<double>::quiet_NaN();
  double sensitivity_peak_frequency_hz = std::numeric_limits<double>::quiet_NaN();
};

struct DofSynthesisSummary {
  bool solved = false;
  std::string message = "not run";
  std::string name;
  config::GainSet continuous, discrete;
  config::Discretization method = config::Discretization::kDare;
  LoopReport continuous_loop, sampled_loop;  // sampled: UIE-LQG with the delay
  LoopReport sampled_lqg_loop;               // the same with d̂_e ≡ 0 (standard LQG)
  double spectral_radius = std::numeric_limits<double>::quiet_NaN();
  double stability_margin = std::numeric_limits<double>::quiet_NaN();  // 1 − ρ
  double decay_rate_per_s = std::numeric_limits<double>::quiet_NaN();  // −ln ρ · rate
  double plant_input_delay_s = 0.0;  // the model's input_delay_s the sampled loop includes
  // The factor synthesize applied to the design's LQI integral weight to meet its
  // disturbance_rejection requirement (rejection.h; 1: the weight as given).
  double integral_weight_scale = 1.0;
  // The factor it applied to the UIE state weight for the requirement's ripple band, and the
  // sampled loop's largest |S| over that band (rejection.h; 1 and NaN: no ripple band).
  double uie_weight_scale = 1.0;
  double sensitivity_ripple_max = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> riccati_reports;  // one brief line per Riccati solve
  double time_s = 0.0;

  std::string BriefReport() const;
  std::string FullReport() const;
};

// Continuous UIE-LQG gains (K_x, K_w, K_r, L, K_d, G_f) on the model (D must be 0).
config::GainSet ContinuousGains(const StateSpaceModel& model, const DofWeights& w,
                                const riccati::RiccatiOptions& ro,
                                std::vector<std::string>* reports);
// Discrete gain set at sample time Ts by `method` (conventions in config/controller_config.h).
config::GainSet DiscreteGains(const StateSpaceModel& model, const config::GainSet& continuous,
                              const DofWeights& w, double Ts, config::Discretization method,
                              const riccati::RiccatiOptions& ro, std::vector<std::string>* reports);

// The discrete (or continuous) controller as a linear system from (r, y) to u, exactly what
// control::DofController executes: state ξ = [ẑ; x_w; x_f] (x_f omitted without UIE),
// ξ⁺ = Ak ξ + Br r + By y (or ξ̇), u = Ck ξ + Dr r + Dy y.
struct ControllerSs {
  Eigen::MatrixXd Ak, Br, By, Ck, Dr, Dy;
};
ControllerSs ControllerStateSpace(const config::GainSet& gains, bool use_uie);

// A linear closed loop from r to y: x⁺ = A x + B r (or ẋ), y = C x.
struct ClosedLoopSystem {
  Eigen::MatrixXd A, B, C;
  double sample_time_s = 0.0;  // 0: continuous
};
// Plant ZOH at Ts with the one-sample input delay (and the model's input_delay_s) + discrete
// controller.
ClosedLoopSystem SampledClosedLoop(const StateSpaceModel& model, const config::GainSet& discrete,
                                   bool use_uie);
ClosedLoopSystem ContinuousClosedLoop(const StateSpaceModel& model,
                                      const config::GainSet& continuous, bool use_uie);
// Loop figures: poles, margins at the plant input, tracking bandwidth, phase lags (the last
// four for SISO loops only; MIMO loops get poles, the rest stays NaN/inf).
// `band_lo_hz`..`band_hi_hz`: the disturbance band of LoopReport::sensitivity_band_max (NaN: none).
LoopReport AnalyzeLoop(const StateSpaceModel& model, const config::GainSet& gains, bool sampled,
                       bool use_uie, int points_per_decade,
                       double band_lo_hz = std::numeric_limits<double>::quiet_NaN(),
                       double band_hi_hz = std::numeric_limits<double>::quiet_NaN());

// The largest |S| = 1 / |1 + L| of the sampled loop (AnalyzeLoop's, SISO) over [lo_hz, hi_hz]
// on 200 log-spaced points.
double SampledSensitivityMax(const StateSpaceModel& model, const config::GainSet& discrete,
                             bool use_uie, double lo_hz, double hi_hz);

// Full per-DOF synthesis. Throws InputError for a bad model/weights and ComputationError for
// no stabilizing Riccati solution or an unstable sampled loop; the latter's message names the
// lowest stable rate found (or that none up to max_search_rate_hz is) and the offending poles.
DofSynthesisSummary SynthesizeDof(const std::string& name, const StateSpaceModel& model,
                                  const DofWeights& w, const SynthesisOptions& options);

}  // namespace vsds::synthesis
