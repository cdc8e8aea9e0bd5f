// Identification speed (issue 3): a 200 000-sample log (plunge drive of system.md section 3,
// 1-150 Hz log chirp at 10 kHz for 20 s, 30 dB sensor noise), order 2, end to end: load the CSV,
// initialize (subspace), refine (Ceres), validate. The parts are timed separately, and dense
// (single shooting) against multiple shooting (SuiteSparse).
//   build/bench/identify_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/linear_systems.h"
#include "identify/identify.h"
#include "identify/internal/refine.h"
#include "ingest/log.h"
#include "matfile/mat_writer.h"
#include "testing/drive_models.h"

namespace {

using namespace vsds;

struct Data {
  Eigen::VectorXd u, y;
  std::string csv_path;
};

const Data& Chirp200k() {
  static const Data d = [] {
    Data r;
    constexpr double kRate = 10000, kDuration = 20;
    const int n = static_cast<int>(kRate * kDuration);
    r.u.resize(n);
    const double k = std::log(150.0 / 1.0) / kDuration;
    for (int i = 0; i < n; ++i) r.u[i] = std::sin(2 * M_PI * (std::exp(k * i / kRate) - 1.0) / k);
    StateSpaceModel m = vsds::testing::SpecPlungeDrive();
    const DiscretePair p = DiscretizeZoh(m.A, m.B, 1 / kRate);
    r.y = SimulateDiscrete(p.Ad, p.Bd, m.C, m.D, Eigen::VectorXd::Zero(2), r.u).col(0);
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    const double sigma = std::sqrt((r.y.array() - r.y.mean()).square().mean()) / 31.6;
    for (int i = 0; i < n; ++i) r.y[i] += sigma * g(rng);
    r.csv_path = (std::filesystem::temp_directory_path() / "vsds_identify_bench.csv").string();
    std::ofstream f(r.csv_path);
    f << "# rate_hz: 10000\nt,u,y\n";
    char buf[96];
    for (int i = 0; i < n; ++i) {
      std::snprintf(buf, sizeof buf, "%.4f,%.9g,%.9g\n", i / kRate, r.u[i], r.y[i]);
      f << buf;
    }
    return r;
  }();
  return d;
}

identify::IdentifyOptions Options(identify::Shooting s) {
  identify::IdentifyOptions o;
  o.refinement.shooting = s;
  return o;
}

void BM_LoadCsv200k(benchmark::State& state) {
  const Data& d = Chirp200k();
  for (auto _ : state)
    benchmark::DoNotOptimize(ingest::LoadLog(d.csv_path, ingest::LogSelection()));
}
BENCHMARK(BM_LoadCsv200k)->Unit(benchmark::kMillisecond);

// The same record as MAT files (t, u, y): a v5 file is read in this process; a v7.3 (HDF5) file in
// a child process with a deadline (ingest's guard against libhdf5 looping on a damaged file), so
// the difference between the two rows is libhdf5 plus the isolation. The child's CPU time is not
// in the CPU column: the wall time is the cost.
void BM_LoadMat200k(benchmark::State& state) {
  const Data& d = Chirp200k();
  const bool v73 = state.range(0) == 1;
  const std::string path = (std::filesystem::temp_directory_path() /
                            (std::string("vsds_identify_bench_") + (v73 ? "v73" : "v5") + ".mat"))
                               .string();
  {
    std::vector<double> t(d.u.size());
    for (size_t k = 0; k < t.size(); ++k) t[k] = double(k) / 10000.0;  // Chirp200k's rate
    matfile::MatWriter w(path, v73 ? matfile::MatVersion::kV73 : matfile::MatVersion::kV5);
    w.WriteColumn("t", t.data(), t.size());
    w.WriteColumn("u", d.u.data(), size_t(d.u.size()));
    w.WriteColumn("y", d.y.data(), size_t(d.y.size()));
    w.Commit();
  }
  for (auto _ : state) benchmark::DoNotOptimize(ingest::LoadLog(path, ingest::LogSelection()));
  state.SetLabel(v73 ? "v7.3, in a child process" : "v5, in process");
  std::filesystem::remove(path);
}
BENCHMARK(BM_LoadMat200k)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// End to end with the default (auto → multiple shooting for this length), parts as counters.
void BM_IdentifyEndToEnd200k(benchmark::State& state) {
  const Data& d = Chirp200k();
  const auto shooting = static_cast<identify::Shooting>(state.range(0));
  // 0: single start, 1: the default (single start above 20 000 samples), 2: forced multi-start.
  const int starts = static_cast<int>(state.range(1));
  double sub = 0, ref = 0, val = 0, fit = 0;
  for (auto _ : state) {
    const ingest::Log log = ingest::LoadLog(d.csv_path, ingest::LogSelection());
    identify::IdentifyOptions o = Options(shooting);
    o.multi_start = starts != 0;
    o.force_multi_start = starts == 2;
    const identify::IdentifyResult r = identify::Identify({log}, o);
    sub = r.summary.subspace_seconds;
    ref = r.summary.refinement_seconds;
    val = r.summary.validation_seconds;
    fit = r.summary.estimation_percent;
  }
  state.counters["subspace_s"] = sub;
  state.counters["refine_s"] = ref;
  state.counters["validate_s"] = val;
  state.counters["fit_pct"] = fit;
  state.SetLabel(std::string(identify::ShootingToString(shooting)) +
                 (starts == 2 ? ", forced multi-start" : ", default starts"));
}
BENCHMARK(BM_IdentifyEndToEnd200k)
    ->Args({static_cast<int>(identify::Shooting::kSingle), 1})
    ->Args({static_cast<int>(identify::Shooting::kMultiple), 1})
    ->Args({static_cast<int>(identify::Shooting::kMultiple), 2})
    ->Unit(benchmark::kMillisecond);

// MIMO: a 2-input 2-output system of order 4 (two coupled modes), 1024 samples of white inputs
// with 1 % output noise (the size of the DaISy CD-player arm estimation part), discrete, end to
// end through IdentifyMimo (multi-start PO-MOESP + DDLC refinement + validation).
void BM_IdentifyMimo2x2Order4(benchmark::State& state) {
  StateSpaceModel m;
  m.A = (Eigen::MatrixXd(4, 4) << 0.9, 0.3, 0, 0, -0.3, 0.9, 0, 0, 0, 0, 0.7, 0.2, 0, 0, -0.2, 0.7)
            .finished();
  m.B = (Eigen::MatrixXd(4, 2) << 1, 0, 0.5, 1, 0, 1, 1, -0.5).finished();
  m.C = (Eigen::MatrixXd(2, 4) << 1, 0, 0.5, 0, 0, 0.7, 1, 0.3).finished();
  m.D = Eigen::MatrixXd::Zero(2, 2);
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(1024, 2);
  for (Eigen::Index i = 0; i < u.size(); ++i) u.data()[i] = g(rng);
  Eigen::MatrixXd y = SimulateDiscrete(m.A, m.B, m.C, m.D, Eigen::VectorXd::Zero(4), u);
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += 0.01 * g(rng);
  const identify::MimoLog log = identify::MakeMimoLog("bench", u, y, 1.0);
  identify::IdentifyOptions o;
  o.order = 4;
  o.time_domain = TimeDomain::kDiscrete;
  o.multi_start = state.range(0) != 0;
  double fit = 0;
  for (auto _ : state) {
    const identify::IdentifyResult r = identify::IdentifyMimo({log}, o);
    fit = r.summary.estimation_percent;
  }
  state.counters["worst_output_fit_pct"] = fit;
  state.SetLabel(o.multi_start ? "multi-start" : "single start");
}
BENCHMARK(BM_IdentifyMimo2x2Order4)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Issue 18's MIMO speed target: 4 inputs, 4 outputs, order 6 (three modes at 0.04, 0.11 and 0.23
// cycles/sample, radii 0.95, 0.9, 0.8, every mode in every output), 5000 samples of white
// inputs, 2 % output noise, outputs in scales 1, 10, 100, 1000 (the weighting's case), discrete,
// end to end through IdentifyMimo with the defaults (multi-start below 20 000 samples). Target:
// within 1 s. The counters give the parts and the full refinement's iterations.
void BM_IdentifyMimo4x4Order6_5000(benchmark::State& state) {
  static const identify::MimoLog log = [] {
    StateSpaceModel m;
    m.A = Eigen::MatrixXd::Zero(6, 6);
    const double f[3] = {0.04, 0.11, 0.23}, r[3] = {0.95, 0.9, 0.8};
    for (int i = 0; i < 3; ++i) {
      const double c = r[i] * std::cos(2 * M_PI * f[i]), sn = r[i] * std::sin(2 * M_PI * f[i]);
      m.A.block(2 * i, 2 * i, 2, 2) << c, sn, -sn, c;
    }
    std::mt19937 rng(18);
    std::normal_distribution<double> g;
    m.B.resize(6, 4);
    m.C.resize(4, 6);
    for (Eigen::Index i = 0; i < m.B.size(); ++i) m.B.data()[i] = g(rng);
    for (Eigen::Index i = 0; i < m.C.size(); ++i) m.C.data()[i] = g(rng);
    for (int o = 0; o < 4; ++o) m.C.row(o) *= std::pow(10.0, o);
    m.D = Eigen::MatrixXd::Zero(4, 4);
    Eigen::MatrixXd u(5000, 4);
    for (Eigen::Index i = 0; i < u.size(); ++i) u.data()[i] = g(rng);
    Eigen::MatrixXd y = SimulateDiscrete(m.A, m.B, m.C, m.D, Eigen::VectorXd::Zero(6), u);
    for (int o = 0; o < 4; ++o) {
      const double sd = std::sqrt((y.col(o).array() - y.col(o).mean()).square().mean());
      for (Eigen::Index k = 0; k < y.rows(); ++k) y(k, o) += 0.02 * sd * g(rng);
    }
    return identify::MakeMimoLog("bench4x4", u, y, 1.0);
  }();
  identify::IdentifyOptions o;
  o.order = 6;
  o.time_domain = TimeDomain::kDiscrete;
  identify::IdentifySummary s;
  for (auto _ : state) s = identify::IdentifyMimo({log}, o).summary;
  state.counters["worst_output_fit_pct"] = s.estimation_percent;
  state.counters["subspace_s"] = s.subspace_seconds;
  state.counters["refine_s"] = s.refinement_seconds;
  state.counters["full_refine_iterations"] = s.refinement.single_shooting_iterations;
  state.counters["weight_rounds"] = s.weighting.rounds;
  state.SetLabel(s.refinement.converged ? "converged"
                                        : "NOT converged: " + s.refinement.termination);
}
BENCHMARK(BM_IdentifyMimo4x4Order6_5000)->Unit(benchmark::kMillisecond)->Iterations(1);

// A DaISy-sized discrete SISO record: 600 samples of a lightly damped order-8 system (modes at
// 0.05, 0.07, 0.13 and 0.3 cycles/sample) driven by low-passed noise, 2 % output noise; order 8
// with D, end to end through Identify (five subspace starts, short refinements, the full
// refinement with covariance, validation on a second record). The discrete companion structure
// is where the sparse sensitivity recursion pays: 66 ms before it, 29-41 ms after (two binaries
// back to back on this machine, --benchmark_min_time=2; the spread is run to run).
void BM_IdentifyDiscreteOrder8_600(benchmark::State& state) {
  static const auto logs = [] {
    const double f[4] = {0.05, 0.07, 0.13, 0.3}, r[4] = {0.98, 0.97, 0.95, 0.8};
    StateSpaceModel m;
    m.time_domain = TimeDomain::kDiscrete;
    m.sample_time_s = 1.0;
    m.A = Eigen::MatrixXd::Zero(8, 8);
    for (int i = 0; i < 4; ++i) {
      const double c = r[i] * std::cos(2 * M_PI * f[i]), sn = r[i] * std::sin(2 * M_PI * f[i]);
      m.A(2 * i, 2 * i) = c;
      m.A(2 * i, 2 * i + 1) = sn;
      m.A(2 * i + 1, 2 * i) = -sn;
      m.A(2 * i + 1, 2 * i + 1) = c;
    }
    m.B = Eigen::MatrixXd::Ones(8, 1);
    m.C = (Eigen::MatrixXd(1, 8) << 1, 0.2, -0.5, 0.3, 0.8, -0.1, 0.4, 0.6).finished();
    m.D = (Eigen::MatrixXd(1, 1) << 0.05).finished();
    std::mt19937 rng(8);
    std::normal_distribution<double> g;
    std::vector<ingest::Log> out;
    for (int rec = 0; rec < 2; ++rec) {
      Eigen::MatrixXd u(600, 1);
      double lp = 0;
      for (int k = 0; k < 600; ++k) u(k, 0) = lp = 0.8 * lp + g(rng);
      Eigen::VectorXd y = SimulateDiscrete(m.A, m.B, m.C, m.D, Eigen::VectorXd::Zero(8), u).col(0);
      const double sigma = 0.02 * std::sqrt((y.array() - y.mean()).square().mean());
      for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
      out.push_back(ingest::MakeLog(rec == 0 ? "est" : "val", u.col(0), y, 1.0));
    }
    return out;
  }();
  identify::IdentifyOptions o;
  o.order = 8;
  o.time_domain = TimeDomain::kDiscrete;
  o.fit_d = true;
  double fit = 0, ref = 0;
  for (auto _ : state) {
    const identify::IdentifyResult r = identify::Identify({logs[0]}, o, {logs[1]});
    fit = r.summary.validation_percent;
    ref = r.summary.refinement_seconds;
  }
  state.counters["val_fit_pct"] = fit;
  state.counters["last_refine_s"] = ref;
}
BENCHMARK(BM_IdentifyDiscreteOrder8_600)->Unit(benchmark::kMillisecond);

// One sensitivity pass of the refinement (SimulateStructureSensitivity: the simulated output and
// its exact derivatives with respect to θ and x0, what one Jacobian evaluation computes) of a
// structure of order n on N samples of a random input: args (n, N, continuous). Discrete with D;
// continuous (the 200 000-sample chirp's structure: Schwarz form at 10 kHz, dense ZOH matrices)
// without. The arithmetic is O(n·p) per sample; this is the part of every refinement iteration
// that scales with the record.
void BM_StructureSensitivity(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), N = static_cast<int>(state.range(1));
  identify::ModelStructure s;
  s.time_domain = state.range(2) != 0 ? TimeDomain::kContinuous : TimeDomain::kDiscrete;
  s.sample_time_s = 1e-4;
  s.time_scale_rad_s = 300;
  s.order = n;
  s.fit_d = state.range(2) == 0;
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  Eigen::VectorXd theta(s.num_params()), u(N);
  for (int k = 0; k < n; ++k) theta[k] = 0.3;  // reflection coefficients tanh(0.3): stable
  for (int k = n; k < s.num_params(); ++k) theta[k] = g(rng);
  for (int k = 0; k < N; ++k) u[k] = g(rng);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(n);
  for (auto _ : state) {
    const identify::StructureSensitivity r =
        identify::SimulateStructureSensitivity(s, theta, x0, u);
    benchmark::DoNotOptimize(r.d_theta.data());
  }
}
BENCHMARK(BM_StructureSensitivity)
    ->Args({2, 512, 0})
    ->Args({6, 512, 0})
    ->Args({8, 600, 0})
    ->Args({2, 200000, 0})
    ->Args({2, 200000, 1})
    ->Unit(benchmark::kMicrosecond);

// The subspace step alone (decimated data, as inside Identify).
void BM_Subspace200k(benchmark::State& state) {
  const Data& d = Chirp200k();
  const ingest::Log log = ingest::MakeLog("bench", d.u, d.y, 1e-4);
  identify::IdentifyOptions o;
  o.refine = false;
  for (auto _ : state) benchmark::DoNotOptimize(identify::Identify({log}, o));
}
BENCHMARK(BM_Subspace200k)->Unit(benchmark::kMillisecond);

// The same record from the plunge drive with a 0.37 ms input delay (3.7 samples), 30 dB noise:
// `--input-delay auto` (11 whole-sample candidates ranked by subspace fit, the fraction refined)
// and the delay given (`--input-delay 0.00037`), end to end on the in-memory log.
const ingest::Log& DelayedChirp200k() {
  static const ingest::Log log = [] {
    const Data& d = Chirp200k();
    StateSpaceModel m = vsds::testing::SpecPlungeDrive();
    m.input_delay_s = 0.37e-3;
    const StateSpaceModel a = DelayAugmentedDiscrete(m, 1e-4);
    Eigen::VectorXd y =
        SimulateDiscrete(a.A, a.B, a.C, a.D, Eigen::VectorXd::Zero(a.num_states()), d.u).col(0);
    std::mt19937 rng(2);
    std::normal_distribution<double> g;
    const double sigma = std::sqrt((y.array() - y.mean()).square().mean()) / 31.6;
    for (Eigen::Index i = 0; i < y.size(); ++i) y[i] += sigma * g(rng);
    return ingest::MakeLog("delayed", d.u, y, 1e-4);
  }();
  return log;
}

void BM_IdentifyInputDelay200k(benchmark::State& state) {
  const ingest::Log& log = DelayedChirp200k();
  identify::IdentifyOptions o;
  const bool estimate = state.range(0) != 0;
  o.estimate_input_delay = estimate;
  if (!estimate) o.input_delay_s = 0.37e-3;
  double sub = 0, ref = 0, delay = 0, fit = 0;
  for (auto _ : state) {
    const identify::IdentifyResult r = identify::Identify({log}, o);
    sub = r.summary.subspace_seconds;
    ref = r.summary.refinement_seconds;
    delay = r.summary.input_delay_s;
    fit = r.summary.estimation_percent;
  }
  state.counters["last_subspace_s"] = sub;
  state.counters["last_refine_s"] = ref;
  state.counters["delay_us"] = 1e6 * delay;
  state.counters["fit_pct"] = fit;
  state.SetLabel(estimate ? "--input-delay auto" : "--input-delay 0.00037");
}
BENCHMARK(BM_IdentifyInputDelay200k)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
