#include "sim/rig.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/json_io.h"
#include "common/linear_systems.h"
#include "common/read_file.h"
#include "common/state_space_json.h"

namespace vsds::sim {

// ---------------------------------------------------------------------------------------------
// Loading

namespace {

// A parameter is a bare number or {"value": x, ...} (the committed files document unit, basis
// and reason beside every value).
double Param(const JsonReader& r, const std::string& key) {
  if (r.Has(key) && r.Raw().at(key).is_object()) return r.Child(key).GetDouble("value");
  return r.GetDouble(key);
}
double NonNegative(const JsonReader& r, const std::string& key) {
  const double v = Param(r, key);
  if (v < 0.0) r.Fail(key, "expected a value >= 0");
  return v;
}
double Positive(const JsonReader& r, const std::string& key) {
  const double v = Param(r, key);
  if (!(v > 0.0)) r.Fail(key, "expected a value > 0");
  return v;
}

DriveChainParameters ReadChain(const JsonReader& r, const std::string& name) {
  DriveChainParameters c;
  const JsonReader m = r.Child("drive_model");
  if (m.Has("file")) {
    // A vsds.model/1 file (e.g. what `vsds identify` wrote), relative to the rig file; its
    // input_delay_s is honoured.
    const std::filesystem::path file(m.GetString("file"));
    const std::filesystem::path resolved =
        file.is_absolute() ? file : std::filesystem::path(r.source()).parent_path() / file;
    c.drive = LoadModel(resolved.string());
    if (c.drive.time_domain != TimeDomain::kContinuous) {
      m.Fail("file",
             "expected a continuous-time drive model, " + resolved.string() + " is discrete");
    }
  } else {
    c.drive.time_domain = TimeDomain::kContinuous;
    c.drive.A = m.GetMatrix("A");
    c.drive.B = m.GetMatrix("B");
    c.drive.C = m.GetMatrix("C");
    c.drive.D = m.Has("D") ? m.GetMatrix("D") : Eigen::MatrixXd::Zero(1, 1);
  }
  c.drive.name = name;
  c.drive.output = {name == "plunge" ? "F" : "T", name == "plunge" ? "N" : "N*m"};
  if (m.Has("input_delay_s")) {
    c.drive.input_delay_s = Param(m, "input_delay_s");
    if (!(c.drive.input_delay_s >= 0.0))
      m.Fail("input_delay_s", "expected a delay in seconds >= 0");
  }
  const std::string problem = c.drive.Validate();
  if (!problem.empty()) m.Fail("", problem);
  if (c.drive.num_inputs() != 1 || c.drive.num_outputs() != 1) {
    m.Fail("", "expected a single-input single-output drive model (voltage -> force)");
  }
  if (c.drive.num_states() > kMaxDriveOrder) {
    m.Fail("A", "expected a drive model of order <= " + std::to_string(kMaxDriveOrder));
  }
  if (Poles(c.drive).real().maxCoeff() >= 0.0) {
    m.Fail("A", "expected a stable drive model (all poles in the left half-plane)");
  }
  c.moving_inertia = NonNegative(r, "moving_inertia");
  const JsonReader f = r.Child("friction");
  c.friction.viscous = NonNegative(f, "viscous");
  c.friction.coulomb = NonNegative(f, "coulomb");
  c.friction.breakaway = NonNegative(f, "breakaway");
  if (c.friction.breakaway < c.friction.coulomb) {
    f.Fail("breakaway", "expected a breakaway (Stribeck peak) level >= the Coulomb level");
  }
  c.friction.stribeck_velocity = Positive(f, "stribeck_velocity");
  c.friction.smoothing_velocity = Positive(f, "smoothing_velocity");
  c.voltage_limit_v = Positive(r, "voltage_limit_v");
  c.input_noise_v = NonNegative(r, "input_noise_v");
  c.input_noise_bandwidth_hz = Positive(r, "input_noise_bandwidth_hz");
  const JsonReader t = r.Child("transducer");
  c.transducer_noise = NonNegative(t, "noise");
  c.transducer_resolution = NonNegative(t, "resolution");
  c.transducer_bias = Param(t, "bias");
  const JsonReader e = r.Child("encoder");
  c.encoder_counts_per_rev = Positive(e, "counts_per_rev");
  c.travel_per_motor_rev = Positive(e, "travel_per_motor_rev");
  if (e.Has("quantization")) {
    const JsonReader qr = e.Child("quantization");
    const std::string how = qr.GetString("value");
    if (!StringToEncoderQuantization(how, &c.encoder_quantization)) {
      qr.Fail("value", "unknown encoder quantization \"" + how + "\" (expected " +
                           EncoderQuantizationNames() + ")");
    }
  }
  c.chirp_amplitude_v = Positive(r, "chirp_amplitude_v");
  if (c.chirp_amplitude_v > c.voltage_limit_v) {
    r.Fail("chirp_amplitude_v", "expected a chirp amplitude within the voltage limit");
  }
  if (r.Has("end_stops")) {  // optional: a chain without it has no stops
    const JsonReader s = r.Child("end_stops");
    c.end_stops.enabled = true;
    c.end_stops.travel_min = Param(s, "travel_min");
    c.end_stops.travel_max = Param(s, "travel_max");
    c.end_stops.stiffness = Param(s, "stiffness");
    c.end_stops.restitution = Param(s, "restitution");
    const std::string problem = c.end_stops.Validate();
    if (!problem.empty()) s.Fail("", problem);
  }
  return c;
}

}  // namespace

std::string RigParameters::Validate() const {
  if (io_delay_samples < 0 || io_delay_samples > 7) return "io_delay_samples must be 0..7";
  if (!(max_step_s > 0.0)) return "max_step_s must be > 0";
  if (!(tunnel.wind_down_mps_per_s > 0.0) || !std::isfinite(tunnel.wind_down_mps_per_s)) {
    return "tunnel.wind_down_mps_per_s must be > 0";
  }
  for (const DriveChainParameters* c : {&plunge, &pitch}) {
    const std::string p = c->drive.Validate();
    if (!p.empty()) return c->drive.name + " drive model: " + p;
    if (c->drive.num_states() > kMaxDriveOrder || c->drive.num_inputs() != 1 ||
        c->drive.num_outputs() != 1) {
      return c->drive.name + " drive model: expected SISO of order <= 4";
    }
    if (!(c->friction.stribeck_velocity > 0.0) || !(c->friction.smoothing_velocity > 0.0)) {
      return "friction velocities must be > 0";
    }
    if (!(c->voltage_limit_v > 0.0) || !(c->encoder_counts_per_rev > 0.0) ||
        !(c->travel_per_motor_rev > 0.0) || c->moving_inertia < 0.0) {
      return "voltage limit, encoder and inertia must be positive";
    }
    const std::string stops = c->end_stops.Validate();
    if (!stops.empty()) return c->drive.name + " " + stops;
  }
  return "";
}

RigParameters LoadRigParameters(const std::string& path) {
  Json storage;
  const JsonReader root = JsonReader::FromFile(path, &storage);
  root.RequireFormat("vsds.rig", {1});
  RigParameters rig;
  rig.source_path = path;
  rig.name = root.GetString("name");
  const double delay = Param(root, "io_delay_samples");
  if (delay < 0.0 || delay > 7.0 || delay != std::floor(delay)) {
    root.Fail("io_delay_samples", "expected an integer number of periods 0..7");
  }
  rig.io_delay_samples = static_cast<int>(delay);
  rig.max_step_s = Positive(root, "max_step_s");
  rig.plunge = ReadChain(root.Child("plunge"), "plunge");
  rig.pitch = ReadChain(root.Child("pitch"), "pitch");
  if (root.Has("tunnel")) {
    rig.tunnel.wind_down_mps_per_s = Positive(root.Child("tunnel"), "wind_down_mps_per_s");
  }
  return rig;
}

std::string DefaultRigParametersPath() { return DataFile("rig/default.json"); }

RigParameters DefaultRigParameters() { return LoadRigParameters(DefaultRigParametersPath()); }

// ---------------------------------------------------------------------------------------------
// SimulatedRig

SimulatedRig::SimulatedRig(const RigParameters& rig, const Scenario& scenario,
                           const RigOptions& options)
    : rig_(rig), scenario_(scenario), options_(options) {
  if (!(options.rate_hz > 0.0) || !std::isfinite(options.rate_hz)) {
    throw InputError("simulated rig: rate_hz must be a positive number, got " +
                     std::to_string(options.rate_hz));
  }
  const std::string problem = rig.Validate();
  if (!problem.empty()) throw InputError("rig parameters " + rig.source_path + ": " + problem);
  period_s_ = 1.0 / options.rate_hz;
  substeps_ = std::max(1, static_cast<int>(std::ceil(period_s_ / rig.max_step_s - 1e-9)));
  step_s_ = period_s_ / substeps_;
  delay_ = rig.io_delay_samples;
  added_mass_ << rig.plunge.moving_inertia, rig.pitch.moving_inertia;
  InitChain(rig.plunge, &plunge_);
  InitChain(rig.pitch, &pitch_);
  fsal_valid_ = plunge_.d == 0.0 && pitch_.d == 0.0;
  ConfigureEndStops();
  Reset();
}

void SimulatedRig::ConfigureEndStops() {
  // Apparent inertia of each DOF at an impact with the other DOF free (Schur complements of
  // M(0) + diag(m_r)): the inertia the bumper decelerates, so the restitution is the configured
  // one.
  const Eigen::Matrix2d m = MassMatrix(scenario_.airfoil, 0.0, added_mass_);
  const double inertia[2] = {m(0, 0) - m(0, 1) * m(1, 0) / m(1, 1),
                             m(1, 1) - m(0, 1) * m(1, 0) / m(0, 0)};
  const EndStopParameters params[2] = {rig_.plunge.end_stops, rig_.pitch.end_stops};
  end_stops_.Configure(params, inertia);
  const double q0[2] = {scenario_.initial.h_m, scenario_.initial.alpha_rad};
  for (int i = 0; i < 2; ++i) {
    const EndStopParameters& p = params[i];
    if (!p.enabled) continue;
    const std::string dof = i == 0 ? "plunge" : "pitch";
    // Fewer than 20 integration steps per contact would make the impact an integration artifact.
    const double t_c = ContactDuration(p.stiffness, inertia[i], p.restitution);
    if (t_c < 20.0 * step_s_) {
      throw InputError("rig parameters " + rig_.source_path + ": " + dof +
                       " end stops: the contact lasts " + std::to_string(t_c) +
                       " s, less than 20 integration steps of " + std::to_string(step_s_) +
                       " s: lower the stiffness or max_step_s");
    }
    if (!options_.restrained && (q0[i] <= p.travel_min || q0[i] >= p.travel_max)) {
      throw InputError("scenario " + scenario_.source_path + ": initial " + dof +
                       " position is outside the rig's end stops [" + std::to_string(p.travel_min) +
                       ", " + std::to_string(p.travel_max) + "]");
    }
  }
}

void SimulatedRig::InitChain(const DriveChainParameters& p, Chain* c) {
  const int n = p.drive.num_states();
  // The drive model's own input delay τ = d·period + ε: in each period the drive input switches
  // from v[k−d−1] to v[k−d] at ε into the period, inside substep j = ⌊ε/h⌋ at s = ε − j·h; that
  // substep gets exact two-piece ZOH maps x(L) = Φ(L) x + Φ(L−s)Γ(s) v_old + Γ(L−s) v_new.
  int d = 0;
  double fraction = 0.0;
  SplitDelay(p.drive.input_delay_s, period_s_, &d, &fraction);
  if (d > kMaxModelDelayPeriods) {
    throw InputError("rig parameters " + rig_.source_path + ": " + p.drive.name +
                     " drive model: input_delay_s " + std::to_string(p.drive.input_delay_s) +
                     " s is more than " + std::to_string(kMaxModelDelayPeriods) +
                     " loop periods at " + std::to_string(options_.rate_hz) + " Hz");
  }
  c->model_delay_periods = d;
  c->has_model_delay = p.drive.input_delay_s > 0.0;
  const double eps = fraction * period_s_;
  c->switch_substep = fraction > 0.0 ? std::min(substeps_ - 1, static_cast<int>(eps / step_s_)) : 0;
  c->switch_s = fraction > 0.0 ? eps - c->switch_substep * step_s_ : 0.0;
  c->bsw_half_old.setZero();
  c->bsw_half_new.setZero();
  c->bsw_full_old.setZero();
  c->bsw_full_new.setZero();
  {
    const double sw = c->switch_s, h = step_s_;
    // Γ(L) and Φ(L) for the pieces (Γ(0) = 0, Φ(0) = I).
    auto piece = [&](double L) {
      return L > 0.0 ? DiscretizeZoh(p.drive.A, p.drive.B, L)
                     : DiscretePair{Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Zero(n, 1)};
    };
    const DiscretePair before = piece(sw);
    if (sw < 0.5 * h) {
      const DiscretePair rest = piece(0.5 * h - sw);
      c->bsw_half_old.head(n) = (rest.Ad * before.Bd).col(0);
      c->bsw_half_new.head(n) = rest.Bd.col(0);
    } else {
      c->bsw_half_old.head(n) = piece(0.5 * h).Bd.col(0);
    }
    const DiscretePair rest = piece(h - sw);
    c->bsw_full_old.head(n) = (rest.Ad * before.Bd).col(0);
    c->bsw_full_new.head(n) = rest.Bd.col(0);
  }
  const DiscretePair full = DiscretizeZoh(p.drive.A, p.drive.B, step_s_);
  const DiscretePair half = DiscretizeZoh(p.drive.A, p.drive.B, 0.5 * step_s_);
  c->ad_full.setZero();
  c->ad_half.setZero();
  c->bd_full.setZero();
  c->bd_half.setZero();
  c->c.setZero();
  c->ad_full.topLeftCorner(n, n) = full.Ad;
  c->ad_half.topLeftCorner(n, n) = half.Ad;
  c->bd_full.head(n) = full.Bd.col(0);
  c->bd_half.head(n) = half.Bd.col(0);
  c->c.head(n) = p.drive.C.row(0).transpose();
  c->d = p.drive.D(0, 0);
  c->moving_inertia = p.moving_inertia;
  c->friction = p.friction;
  c->voltage_limit_v = p.voltage_limit_v;
  // AR(1) sampled at the loop rate with the first-order bandwidth's pole; gain keeps the RMS.
  c->noise_phi = std::exp(-2.0 * M_PI * p.input_noise_bandwidth_hz * period_s_);
  c->noise_gain = p.input_noise_v * std::sqrt(1.0 - c->noise_phi * c->noise_phi);
  c->transducer_noise = p.transducer_noise;
  c->transducer_resolution = p.transducer_resolution;
  c->transducer_bias = p.transducer_bias;
  c->q_per_count = p.q_per_count();
  c->encoder_quantization = p.encoder_quantization;
}

void SimulatedRig::Reset() noexcept {
  // The seed goes through splitmix64's finalizer once. The stream steps its state by the golden
  // gamma, so a state of seed x gamma (as before) made seed s + k the stream of seed s k draws
  // later: "independent" seeds of a sweep ensemble shared all but k of their draws.
  rng_state_ = SplitMix64Finalize(options_.seed + 0x632BE59BD9B4E019ULL);
  has_spare_gaussian_ = false;
  for (Chain* c : {&plunge_, &pitch_}) {
    c->x.setZero();
    c->noise_v = 0.0;
    for (double& v : c->pending_v) v = 0.0;
    for (double& v : c->drive_input_v) v = 0.0;
  }
  ring_pos_ = 0;
  drive_ring_pos_ = 0;
  end_stops_.Reset();
  sequence_ = 0;
  time_s_ = 0.0;
  nonfinite_inputs_ = 0;
  airspeed_mps_ = scenario_.airspeed_mps;
  wind_off_requested_ = false;
  if (options_.restrained) {
    x_.setZero();
  } else {
    const InitialState& in = scenario_.initial;
    x_ << in.h_m, in.alpha_rad, in.h_dot_m_s, in.alpha_dot_rad_s;
  }
  truth_ = RigTruth{};
  last_drive_input_v_[0] = last_drive_input_v_[1] = 0.0;
  cos_alpha_ = std::cos(x_(1));
  sin_alpha_ = std::sin(x_(1));
  friction_.setZero();
  dx_.setZero();
  if (!options_.restrained) dx_ = Derivative(x_, Eigen::Vector2d::Zero(), &friction_);
  UpdateOutputs(dx_);
}

Eigen::Vector2d SimulatedRig::FrictionForce(const AirfoilState& x) const noexcept {
  return Eigen::Vector2d(plunge_.friction.Force(x(2)), pitch_.friction.Force(x(3)));
}

namespace {
// cos and sin of α0 + δ from those of α0. For the RK4 stages |δ| ≤ h |α̇| ~ 1e-3, where the
// truncated series are exact to roundoff (next terms δ⁸/8! and δ⁹/9! < 1e-20 for |δ| < 1e-2); this
// replaces three of the four sincos calls per step, the largest single cost of Step().
inline void RotatedCosSin(double c0, double s0, double alpha0, double delta, double* c,
                          double* s) noexcept {
  if (std::abs(delta) < 1e-2) {
    const double d2 = delta * delta;
    const double cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
    const double sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    *c = c0 * cd - s0 * sd;
    *s = s0 * cd + c0 * sd;
  } else {
    *c = std::cos(alpha0 + delta);
    *s = std::sin(alpha0 + delta);
  }
}
}  // namespace

AirfoilState SimulatedRig::Derivative(const AirfoilState& x, const Eigen::Vector2d& drive_force,
                                      Eigen::Vector2d* friction) const noexcept {
  double c, s;
  RotatedCosSin(cos_alpha_, sin_alpha_, x_(1), x(1) - x_(1), &c, &s);
  // The stops act on the rig's moving parts like friction does: the transducer reads them.
  const Eigen::Vector2d f = end_stops_.enabled()
                                ? Eigen::Vector2d(FrictionForce(x) + end_stops_.Force(x))
                                : FrictionForce(x);
  if (friction != nullptr) *friction = f;
  return AirfoilDerivative(scenario_.airfoil, airspeed_mps_, x, c, s, drive_force + f, added_mass_);
}

double SimulatedRig::NextGaussian() noexcept {
  if (has_spare_gaussian_) {
    has_spare_gaussian_ = false;
    return spare_gaussian_;
  }
  auto next_uniform = [this]() {  // splitmix64 -> (0, 1]
    const uint64_t z = SplitMix64Finalize(rng_state_ += 0x9E3779B97F4A7C15ULL);
    return (static_cast<double>(z >> 11) + 1.0) * (1.0 / 9007199254740992.0);
  };
  // Marsaglia's polar method: no trigonometry (Box–Muller's sin/cos were a fifth of the step).
  // Each try is accepted with probability π/4; 64 rejections in a row (probability 1e-43) fall
  // back to Box–Muller so the worst case stays bounded.
  for (int attempt = 0; attempt < 64; ++attempt) {
    const double a = 2.0 * next_uniform() - 1.0;
    const double b = 2.0 * next_uniform() - 1.0;
    const double r2 = a * a + b * b;
    if (r2 < 1.0 && r2 > 0.0) {
      const double factor = std::sqrt(-2.0 * std::log(r2) / r2);
      spare_gaussian_ = b * factor;
      has_spare_gaussian_ = true;
      return a * factor;
    }
  }
  const double radius = std::sqrt(-2.0 * std::log(next_uniform()));
  const double angle = 2.0 * M_PI * next_uniform();
  spare_gaussian_ = radius * std::sin(angle);
  has_spare_gaussian_ = true;
  return radius * std::cos(angle);
}

void SimulatedRig::UpdateOutputs(const AirfoilState& dx) noexcept {
  const double f_d[2] = {plunge_.c.dot(plunge_.x), pitch_.c.dot(pitch_.x)};
  // Feedthrough D of the drive model acts on the voltage applied in the period just finished.
  const Eigen::Vector2d& f_fric = friction_;
  double f_s[2];
  const Chain* chains[2] = {&plunge_, &pitch_};
  for (int i = 0; i < 2; ++i) {
    const Chain& c = *chains[i];
    const double drive = f_d[i] + c.d * last_drive_input_v_[i];
    f_s[i] = drive + c.moving_inertia * dx(2 + i) + f_fric(i);
  }
  truth_.time_s = time_s_;
  truth_.h_m = x_(0);
  truth_.alpha_rad = x_(1);
  truth_.h_dot_m_s = x_(2);
  truth_.alpha_dot_rad_s = x_(3);
  truth_.drive_force_n = f_d[0] + plunge_.d * last_drive_input_v_[0];
  truth_.drive_torque_nm = f_d[1] + pitch_.d * last_drive_input_v_[1];
  truth_.force_n = f_s[0];
  truth_.torque_nm = f_s[1];
  double reading[2];
  for (int i = 0; i < 2; ++i) {
    const Chain& c = *chains[i];
    double r = f_s[i] + c.transducer_bias + c.transducer_noise * NextGaussian();
    if (c.transducer_resolution > 0.0) {
      r = std::round(r / c.transducer_resolution) * c.transducer_resolution;
    }
    reading[i] = r;
  }
  measurement_.sequence = sequence_;
  measurement_.time_s = time_s_;
  measurement_.encoder_counts[0] =
      QuantizeToCount(x_(0), plunge_.q_per_count, plunge_.encoder_quantization);
  measurement_.encoder_counts[1] =
      QuantizeToCount(x_(1), pitch_.q_per_count, pitch_.encoder_quantization);
  measurement_.force_n = reading[0];
  measurement_.torque_nm = reading[1];
  measurement_.has_truth = true;
  measurement_.truth_h_m = truth_.h_m;
  measurement_.truth_alpha_rad = truth_.alpha_rad;
  measurement_.truth_h_dot_m_s = truth_.h_dot_m_s;
  measurement_.truth_alpha_dot_rad_s = truth_.alpha_dot_rad_s;
  measurement_.truth_force_n = truth_.force_n;
  measurement_.truth_torque_nm = truth_.torque_nm;
  measurement_.airspeed_mps = airspeed_mps_;
}

void SimulatedRig::Step(double u_plunge_v, double u_pitch_v) noexcept {
  constexpr int kRing = 8;
  if (wind_off_requested_ && airspeed_mps_ > 0.0) {
    // Constant within the period; the derivative carried over (FSAL) was at the old airspeed.
    airspeed_mps_ = std::max(0.0, airspeed_mps_ - rig_.tunnel.wind_down_mps_per_s * period_s_);
    dx_ =
        Derivative(x_, Eigen::Vector2d(plunge_.c.dot(plunge_.x), pitch_.c.dot(pitch_.x)), nullptr);
  }
  const double commanded[2] = {u_plunge_v, u_pitch_v};
  Chain* chains[2] = {&plunge_, &pitch_};
  double u_drive[2], u_old[2];
  for (int i = 0; i < 2; ++i) {
    Chain& c = *chains[i];
    double u = commanded[i];
    if (!std::isfinite(u)) {
      u = 0.0;
      ++nonfinite_inputs_;
    }
    c.pending_v[ring_pos_] = u;
    const double applied = c.pending_v[(ring_pos_ - delay_ + kRing) % kRing];
    const double saturated = std::clamp(applied, -c.voltage_limit_v, c.voltage_limit_v);
    truth_.applied_voltage_v[i] = saturated;
    c.noise_v = c.noise_phi * c.noise_v + c.noise_gain * NextGaussian();
    u_drive[i] = saturated + c.noise_v;
    // The drive model's own delay: this period's input switches from v[k−d−1] to v[k−d].
    c.drive_input_v[drive_ring_pos_] = u_drive[i];
    if (c.has_model_delay) {
      u_old[i] =
          c.drive_input_v[(drive_ring_pos_ - c.model_delay_periods - 1 + kDriveRing) % kDriveRing];
      u_drive[i] =
          c.drive_input_v[(drive_ring_pos_ - c.model_delay_periods + kDriveRing) % kDriveRing];
    } else {
      u_old[i] = u_drive[i];
    }
    last_drive_input_v_[i] = u_drive[i];
  }
  ring_pos_ = (ring_pos_ + 1) % kRing;
  drive_ring_pos_ = (drive_ring_pos_ + 1) % kDriveRing;

  AirfoilState k1 = AirfoilState::Zero();
  for (int s = 0; s < substeps_; ++s) {
    // The drive states are linear in the held voltage: exact ZOH at the RK4 stage times (with
    // the drive model's delay, the input held in this substep is v_old before the switch and
    // v_new after it; the switching substep has its own two-piece maps).
    DriveState xh_p, xh_a, xf_p, xf_a;
    double v0[2], vh[2];  // input at the substep's start and middle (for the feedthrough)
    DriveState* xh[2] = {&xh_p, &xh_a};
    DriveState* xf[2] = {&xf_p, &xf_a};
    for (int i = 0; i < 2; ++i) {
      const Chain& c = *chains[i];
      if (!c.has_model_delay || s > c.switch_substep ||
          (s == c.switch_substep && c.switch_s == 0.0)) {
        *xh[i] = c.ad_half * c.x + c.bd_half * u_drive[i];
        *xf[i] = c.ad_full * c.x + c.bd_full * u_drive[i];
        v0[i] = vh[i] = u_drive[i];
      } else if (s < c.switch_substep) {
        *xh[i] = c.ad_half * c.x + c.bd_half * u_old[i];
        *xf[i] = c.ad_full * c.x + c.bd_full * u_old[i];
        v0[i] = vh[i] = u_old[i];
      } else {
        *xh[i] = c.ad_half * c.x + c.bsw_half_old * u_old[i] + c.bsw_half_new * u_drive[i];
        *xf[i] = c.ad_full * c.x + c.bsw_full_old * u_old[i] + c.bsw_full_new * u_drive[i];
        v0[i] = u_old[i];
        vh[i] = c.switch_s < 0.5 * step_s_ ? u_drive[i] : u_old[i];
      }
    }
    if (!options_.restrained) {
      const Eigen::Vector2d f0(plunge_.c.dot(plunge_.x) + plunge_.d * v0[0],
                               pitch_.c.dot(pitch_.x) + pitch_.d * v0[1]);
      const Eigen::Vector2d fh(plunge_.c.dot(xh_p) + plunge_.d * vh[0],
                               pitch_.c.dot(xh_a) + pitch_.d * vh[1]);
      const Eigen::Vector2d f1(plunge_.c.dot(xf_p) + plunge_.d * u_drive[0],
                               pitch_.c.dot(xf_a) + pitch_.d * u_drive[1]);
      const double h = step_s_;
      // FSAL: without feedthrough the derivative at the end of the last step is this step's k1.
      k1 = (s == 0 && fsal_valid_) ? dx_ : Derivative(x_, f0, nullptr);
      const AirfoilState k2 = Derivative(x_ + 0.5 * h * k1, fh, nullptr);
      const AirfoilState k3 = Derivative(x_ + 0.5 * h * k2, fh, nullptr);
      const AirfoilState k4 = Derivative(x_ + h * k3, f1, nullptr);
      x_ += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      // Exact values at the new state (no accumulation of the rotations across steps).
      cos_alpha_ = std::cos(x_(1));
      sin_alpha_ = std::sin(x_(1));
      end_stops_.Observe(x_);
    }
    plunge_.x = xf_p;
    pitch_.x = xf_a;
  }
  ++sequence_;
  time_s_ = static_cast<double>(sequence_) * period_s_;
  if (!options_.restrained) {
    const Eigen::Vector2d f_end(plunge_.c.dot(plunge_.x) + plunge_.d * u_drive[0],
                                pitch_.c.dot(pitch_.x) + pitch_.d * u_drive[1]);
    dx_ = Derivative(x_, f_end, &friction_);
  }
  UpdateOutputs(dx_);
}

// ---------------------------------------------------------------------------------------------
// Reference simulations

namespace {

template <typename SupportForce>
Trajectory IntegrateAirfoil(const Scenario& s, double duration_s, double rate_hz,
                            const Eigen::Vector2d& added_mass, SupportForce support,
                            std::vector<double>* force_n, std::vector<double>* torque_nm) {
  if (!(rate_hz > 0.0) || !(duration_s >= 0.0)) {
    throw InputError("simulation: expected rate_hz > 0 and duration_s >= 0");
  }
  const double h = 1.0 / rate_hz;
  const size_t n = static_cast<size_t>(std::floor(duration_s * rate_hz + 1e-9)) + 1;
  Trajectory tr;
  for (auto* v : {&tr.t, &tr.h, &tr.alpha, &tr.h_dot, &tr.alpha_dot}) v->reserve(n);
  AirfoilState x;
  x << s.initial.h_m, s.initial.alpha_rad, s.initial.h_dot_m_s, s.initial.alpha_dot_rad_s;
  const double u = s.airspeed_mps;
  auto f = [&](const AirfoilState& y) {
    return AirfoilDerivative(s.airfoil, u, y, support(y), added_mass);
  };
  for (size_t k = 0; k < n; ++k) {
    tr.t.push_back(static_cast<double>(k) * h);
    tr.h.push_back(x(0));
    tr.alpha.push_back(x(1));
    tr.h_dot.push_back(x(2));
    tr.alpha_dot.push_back(x(3));
    const AirfoilState k1 = f(x);
    if (force_n != nullptr || torque_nm != nullptr) {
      const Eigen::Vector2d felt = support(x) + added_mass.cwiseProduct(k1.tail<2>());
      if (force_n != nullptr) force_n->push_back(felt(0));
      if (torque_nm != nullptr) torque_nm->push_back(felt(1));
    }
    if (k + 1 == n) break;
    const AirfoilState k2 = f(x + 0.5 * h * k1);
    const AirfoilState k3 = f(x + 0.5 * h * k2);
    const AirfoilState k4 = f(x + h * k3);
    x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    if (!x.allFinite()) {
      throw ComputationError("simulation of scenario '" + s.name +
                             "' diverged at t = " + std::to_string(tr.t.back()) + " s");
    }
  }
  return tr;
}

}  // namespace

Trajectory SimulateIdealSprings(const Scenario& scenario, double duration_s, double rate_hz) {
  return IntegrateAirfoil(
      scenario, duration_s, rate_hz, Eigen::Vector2d::Zero(),
      [&](const AirfoilState& x) { return VirtualForce(scenario, x); }, nullptr, nullptr);
}

Trajectory SimulateUncompensatedRig(const Scenario& scenario, const RigParameters& rig,
                                    double duration_s, double rate_hz, std::vector<double>* force_n,
                                    std::vector<double>* torque_nm) {
  const Eigen::Vector2d added(rig.plunge.moving_inertia, rig.pitch.moving_inertia);
  return IntegrateAirfoil(
      scenario, duration_s, rate_hz, added,
      [&](const AirfoilState& x) {
        return Eigen::Vector2d(
            VirtualForce(scenario, x) +
            Eigen::Vector2d(rig.plunge.friction.Force(x(2)), rig.pitch.friction.Force(x(3))));
      },
      force_n, torque_nm);
}

void WriteTrajectoryCsv(const std::string& path, const Trajectory& tr,
                        const std::string& description) {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os << "# vsds airfoil trajectory\n# simulation: " << description << "\n";
    os << "t,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s\n";
    char line[200];
    for (size_t k = 0; k < tr.t.size(); ++k) {
      std::snprintf(line, sizeof(line), "%.10g,%.10g,%.10g,%.10g,%.10g\n", tr.t[k], tr.h[k],
                    tr.alpha[k], tr.h_dot[k], tr.alpha_dot[k]);
      os << line;
    }
  });
}

}  // namespace vsds::sim
