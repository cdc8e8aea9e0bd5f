// vsds_peers_timer: in-process timings of the vsds libraries for tests/bench/peers/run_peers.py, so
// the vsds column of reports/benchmarks.md is measured the way the Octave and SciPy columns are
// (median of repeated calls inside one process, no process start-up, no file parsing in the loop).
//
// Reads one JSON request on stdin, prints one JSON object on stdout:
//   {"op":"riccati","problem":FILE,"discrete":bool,"budget_s":S}
//       -> {"time_s": median, "time_min_s", "repeats"}  of SolveCare/SolveDare on the parsed
//       problem
//   {"op":"step","config":CONTROLLER.json,"law":LAW.json,"steps":N,"repeats":R}
//       -> {"time_per_step_s", "time_per_step_min_s", "steps", "repeats", "checksum"}
//       one period = DiscreteMeso::Step + the virtual spring-damper references + two
//       DofController::Step (UIE-LQG) + slew/voltage limits, i.e. the law the peers evaluate.
//   {"op":"ident","est":FILE,"val":FILE,"inputs":[..],"outputs":[..],"sample_time":S|null,
//    "order":n,"discrete":bool,"block_rows":s,"fit_d":bool,"allow_unstable":bool,
//    "noise_model":"output-error"|"innovations","repeats":R}
//       -> {"time_s": median, "time_min_s", "repeats", "validation_percent"}  of (read both logs +
//       identify::Identify / IdentifyMimo with the CLI's defaults otherwise, detrend none), i.e.
//       what `vsds identify` does minus writing the model file; the Octave column times (read the
//       file + n4sid) the same way.
// Exit status 2 for a bad request, 1 when the library throws.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/json_io.h"
#include "riccati/riccati.h"
#include "riccati/riccati_io.h"
#if VSDS_PEERS_HAVE_IDENT
#include "identify/identify.h"
#include "ingest/log.h"
#endif
#if VSDS_PEERS_HAVE_STEP
#include "config/controller_config.h"
#include "control/dof_controller.h"
#include "observer/meso.h"
#endif

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Keeps the optimizer from discarding a result that is otherwise unused.
volatile double g_sink = 0.0;

vsds::Json TimeRiccati(const vsds::Json& req) {
  const std::string path = req.at("problem").get<std::string>();
  const bool discrete = req.value("discrete", false);
  const double budget_s = req.value("budget_s", 0.5);
  vsds::Json storage;
  const vsds::JsonReader reader = vsds::JsonReader::FromFile(path, &storage);
  const vsds::riccati::RiccatiProblem problem = vsds::riccati::RiccatiProblemFromJson(reader);
  std::vector<double> times;
  const Clock::time_point start = Clock::now();
  // At least 5 solves, then until the budget is spent (same rule as the Octave and SciPy servers).
  while (times.size() < 5 || (Seconds(Clock::now() - start) < budget_s && times.size() < 100000)) {
    const Clock::time_point t0 = Clock::now();
    const vsds::riccati::RiccatiSummary s =
        discrete ? vsds::riccati::SolveDare(problem) : vsds::riccati::SolveCare(problem);
    times.push_back(Seconds(Clock::now() - t0));
    g_sink = g_sink + s.X(0, 0);
  }
  return {{"time_s", Median(times)},
          {"time_min_s", *std::min_element(times.begin(), times.end())},
          {"repeats", times.size()}};
}

#if VSDS_PEERS_HAVE_IDENT
vsds::Json TimeIdentify(const vsds::Json& req) {
  namespace id = vsds::identify;
  const std::string est = req.at("est").get<std::string>(), val = req.at("val").get<std::string>();
  const auto inputs = req.at("inputs").get<std::vector<std::string>>();
  const auto outputs = req.at("outputs").get<std::vector<std::string>>();
  vsds::ingest::LogSelection sel;
  sel.input = inputs.front();
  sel.output = outputs.front();
  sel.detrend = vsds::ingest::Detrend::kNone;
  if (req.contains("sample_time") && !req.at("sample_time").is_null()) {
    sel.sample_time_s = req.at("sample_time").get<double>();
  }
  id::IdentifyOptions o;
  o.order = req.at("order").get<int>();
  o.time_domain =
      req.value("discrete", false) ? vsds::TimeDomain::kDiscrete : vsds::TimeDomain::kContinuous;
  o.subspace.block_rows = req.value("block_rows", 0);
  o.fit_d = req.value("fit_d", false);
  o.allow_unstable = req.value("allow_unstable", false);
  if (!id::StringToNoiseModel(req.value("noise_model", std::string("output-error")),
                              &o.noise_model)) {
    throw vsds::InputError("vsds_peers_timer: unknown noise_model");
  }
  const bool mimo = inputs.size() > 1 || outputs.size() > 1;
  if (mimo) {
    for (const auto& i : inputs) o.inputs.push_back({i, "V"});
    for (const auto& j : outputs) o.outputs.push_back({j, ""});
  }
  const int repeats = req.value("repeats", 5);
  std::vector<double> times;
  double fit = 0.0;
  for (int rep = 0; rep < repeats; ++rep) {
    const Clock::time_point t0 = Clock::now();
    id::IdentifyResult r;
    if (mimo) {
      r = id::IdentifyMimo({id::LoadMimoLog(est, sel, inputs, outputs)}, o,
                           {id::LoadMimoLog(val, sel, inputs, outputs)});
    } else {
      r = id::Identify({vsds::ingest::LoadLog(est, sel)}, o, {vsds::ingest::LoadLog(val, sel)});
    }
    times.push_back(Seconds(Clock::now() - t0));
    fit = r.summary.validation_percent;
  }
  g_sink = g_sink + fit;
  return {{"time_s", Median(times)},
          {"time_min_s", *std::min_element(times.begin(), times.end())},
          {"repeats", times.size()},
          {"validation_percent", fit}};
}
#endif

#if VSDS_PEERS_HAVE_STEP
struct DofLaw {
  std::vector<double> stiffness_poly;
  double damping = 0.0, sign = 1.0, voltage_max_v = 0.0, slew_v = 0.0;  // slew per period
};

vsds::Json TimeStep(const vsds::Json& req) {
  const vsds::config::ControllerConfig cfg =
      vsds::config::LoadControllerConfig(req.at("config").get<std::string>());
  // The reference laws and limits as the peers use them (run_peers.py writes both from the config).
  vsds::Json law_storage;
  const vsds::JsonReader law =
      vsds::JsonReader::FromFile(req.at("law").get<std::string>(), &law_storage);
  const double rate_hz = cfg.rate_hz;
  const double T = 1.0 / rate_hz;
  const char* names[2] = {"plunge", "pitch"};
  DofLaw laws[2];
  for (int k = 0; k < 2; ++k) {
    const vsds::JsonReader d = law.Child("dofs").Child(names[k]);
    const Eigen::VectorXd poly = d.GetVector("stiffness_poly");
    laws[k].stiffness_poly.assign(poly.data(), poly.data() + poly.size());
    laws[k].damping = d.GetDouble("damping");
    laws[k].sign = d.GetDouble("sign");
    laws[k].voltage_max_v = d.GetDouble("voltage_max_v");
    laws[k].slew_v = d.GetDouble("slew_v_per_s") * T;
  }
  vsds::observer::DiscreteMeso meso(cfg.meso, rate_hz);
  vsds::control::DofController ctl[2] = {vsds::control::DofController(cfg.dofs.at("plunge"), true),
                                         vsds::control::DofController(cfg.dofs.at("pitch"), true)};
  const int n = req.value("steps", 200000);
  const int repeats = req.value("repeats", 5);
  // The same synthetic measurements as the peers (2.5 Hz motion and forces).
  std::vector<Eigen::Vector2d> q(n), f(n);
  const double w = 2.0 * M_PI * 2.5;
  for (int i = 0; i < n; ++i) {
    const double t = i * T;
    q[i] = Eigen::Vector2d(0.01 * std::sin(w * t), 0.05 * std::sin(w * t + 0.3));
    f[i] = Eigen::Vector2d(2.0 * std::sin(w * t + 0.1), 0.02 * std::sin(w * t + 0.4));
  }
  std::vector<double> times;
  double checksum = 0.0;
  for (int rep = 0; rep < repeats; ++rep) {
    meso.Reset(q[0]);
    ctl[0].Reset();
    ctl[1].Reset();
    double u_prev[2] = {0.0, 0.0};
    const Clock::time_point t0 = Clock::now();
    for (int i = 0; i < n; ++i) {
      meso.Step(q[i]);
      const Eigen::Vector2d qh = meso.position(), vh = meso.velocity();
      for (int k = 0; k < 2; ++k) {
        const DofLaw& l = laws[k];
        double kq = 0.0;  // Horner: k(q) = Σ k_i q^i
        for (auto it = l.stiffness_poly.rbegin(); it != l.stiffness_poly.rend(); ++it)
          kq = kq * qh[k] + *it;
        const double r = l.sign * (l.damping * vh[k] + kq * qh[k]);
        double u = ctl[k].Step(r, f[i][k]);
        u = u_prev[k] + std::clamp(u - u_prev[k], -l.slew_v, l.slew_v);
        u = std::clamp(u, -l.voltage_max_v, l.voltage_max_v);
        u_prev[k] = u;
      }
    }
    times.push_back(Seconds(Clock::now() - t0));
    checksum = u_prev[0] + u_prev[1];
  }
  g_sink = g_sink + checksum;
  return {{"time_per_step_s", Median(times) / n},
          {"time_per_step_min_s", *std::min_element(times.begin(), times.end()) / n},
          {"steps", n},
          {"repeats", repeats},
          {"checksum", checksum},
          {"ok", true}};
}
#endif

}  // namespace

int main() {
  try {
    const std::string text((std::istreambuf_iterator<char>(std::cin)),
                           std::istreambuf_iterator<char>());
    const vsds::Json req = vsds::Json::parse(text);
    const std::string op = req.at("op").get<std::string>();
    vsds::Json out;
    if (op == "riccati") {
      out = TimeRiccati(req);
#if VSDS_PEERS_HAVE_IDENT
    } else if (op == "ident") {
      out = TimeIdentify(req);
#endif
#if VSDS_PEERS_HAVE_STEP
    } else if (op == "step") {
      out = TimeStep(req);
#endif
    } else {
      std::fprintf(stderr, "vsds_peers_timer: unsupported op '%s' in this build\n", op.c_str());
      return 2;
    }
    std::printf("%s\n", out.dump().c_str());
    return 0;
  } catch (const vsds::Json::exception& e) {
    std::fprintf(stderr, "vsds_peers_timer: bad request: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vsds_peers_timer: %s\n", e.what());
    return 1;
  }
}
