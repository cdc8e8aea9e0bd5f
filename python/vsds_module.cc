// The extension behind the Python package `vsds` (python/vsds/__init__.py): the library calls the
// CLI makes, on NumPy arrays. Arrays going out own their Eigen storage through a capsule (no copy);
// arrays coming in bind as Eigen::Ref where the layout allows (float64, contiguous). Every long
// computation runs with the GIL released. vsds::InputError and vsds::ComputationError become
// vsds.InputError and vsds.ComputationError (both vsds.Error) with the same message.
#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "analysis/flutter.h"
#include "apps/vsds/identify_flags.h"
#include "bundle/run.h"
#include "bundle/run_summary.h"
#include "common/error.h"
#include "common/json_io.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "config/controller_config.h"
#include "config/discretization.h"
#include "identify/types.h"
#include "ingest/log.h"
#include "observer/meso_file.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/tuner.h"
#include "riccati/riccati.h"
#include "riccati/riccati_io.h"
#include "sim/scenario.h"
#include "synthesis/design.h"

namespace py = pybind11;

namespace vsds::python {
namespace {

// A NumPy array viewing `m`'s storage, which the array then owns (freed with the array).
template <typename M>
py::array Owned(M&& value) {
  using T = std::decay_t<M>;
  using S = typename T::Scalar;
  auto* p = new T(std::forward<M>(value));
  py::capsule owner(p, [](void* q) { delete static_cast<T*>(q); });
  if constexpr (T::ColsAtCompileTime == 1) {
    return py::array_t<S>({static_cast<py::ssize_t>(p->size())}, {sizeof(S)}, p->data(), owner);
  } else {
    // Eigen's column-major layout: NumPy strides (element, rows × element).
    return py::array_t<S>(
        {static_cast<py::ssize_t>(p->rows()), static_cast<py::ssize_t>(p->cols())},
        {static_cast<py::ssize_t>(sizeof(S)), static_cast<py::ssize_t>(sizeof(S) * p->rows())},
        p->data(), owner);
  }
}

// JSON documents cross as Python dicts through the json module: nlohmann writes the shortest
// decimal that reads back as the same double, and Python's float() reads it exactly.
py::object ToPython(const Json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

py::dict ModelArrays(const StateSpaceModel& m) {
  py::dict d;
  d["A"] = Owned(Eigen::MatrixXd(m.A));
  d["B"] = Owned(Eigen::MatrixXd(m.B));
  d["C"] = Owned(Eigen::MatrixXd(m.C));
  d["D"] = Owned(Eigen::MatrixXd(m.D));
  return d;
}

py::dict LoadLog(const std::string& path, const std::string& input, const std::string& output,
                 const std::string& time, double sample_time_s, const std::string& detrend,
                 int decimate) {
  ingest::LogSelection sel;
  sel.input = input;
  sel.output = output;
  sel.time = time;
  sel.sample_time_s = sample_time_s;
  sel.decimation = decimate;
  const auto names = identify::EnumNameMap(identify::kDetrends, ingest::DetrendName);
  const auto it = names.find(detrend);
  if (it == names.end()) {
    throw InputError("detrend: expected " +
                     identify::EnumNameList(identify::kDetrends, ingest::DetrendName) + ", got '" +
                     detrend + "'");
  }
  sel.detrend = it->second;
  std::string why;
  if (!sel.IsValid(&why)) throw InputError("load_log: " + why);
  ingest::Log log;
  {
    py::gil_scoped_release release;
    log = ingest::LoadLog(path, sel);
  }
  py::dict d;
  d["source"] = log.source;
  d["format"] = log.format;
  d["input_name"] = log.input_name;
  d["output_name"] = log.output_name;
  d["sample_time_s"] = log.sample_time_s;
  d["start_time_s"] = log.start_time_s;
  d["raw_samples"] = log.raw_samples;
  d["input_offset"] = log.input_offset;
  d["output_offset"] = log.output_offset;
  d["metadata"] = log.metadata;
  d["u"] = Owned(std::move(log.u));
  d["y"] = Owned(std::move(log.y));
  return d;
}

// Array logs from dicts {"u", "y", "sample_time_s"[, "label"]} (what load_log returns works too).
std::vector<cli::ArrayLog> ArrayLogs(const std::vector<py::dict>& dicts, const char* what) {
  std::vector<cli::ArrayLog> logs;
  for (size_t k = 0; k < dicts.size(); ++k) {
    const py::dict& d = dicts[k];
    for (const char* key : {"u", "y", "sample_time_s"}) {
      if (!d.contains(key)) {
        throw vsds::InputError(std::string(what) + "[" + std::to_string(k) + "]: key '" + key +
                               "' missing (a log as arrays is {\"u\", \"y\", \"sample_time_s\"})");
      }
    }
    cli::ArrayLog l;
    l.label = d.contains("label") ? py::str(d["label"]).cast<std::string>()
                                  : std::string(what) + "[" + std::to_string(k) + "]";
    // One copy into the log (MakeLog preprocesses its own vectors anyway).
    l.u = d["u"].cast<Eigen::VectorXd>();
    l.y = d["y"].cast<Eigen::VectorXd>();
    l.sample_time_s = d["sample_time_s"].cast<double>();
    logs.push_back(std::move(l));
  }
  return logs;
}

// `vsds identify FLAGS...` as a call: the CLI's own parser and run (apps/vsds/identify_flags.h),
// with logs given as arrays after the --log / --validate files.
py::dict Identify(const std::vector<std::string>& flags, const std::vector<py::dict>& arrays,
                  const std::vector<py::dict>& validation_arrays) {
  const std::vector<cli::ArrayLog> logs = ArrayLogs(arrays, "log");
  const std::vector<cli::ArrayLog> validation = ArrayLogs(validation_arrays, "validate");
  identify::IdentifyResult r;
  std::string out;
  {
    py::gil_scoped_release release;
    r = cli::IdentifyWithFlags(flags, &out, logs, validation);
  }
  py::dict d = ModelArrays(r.model);
  d["model"] = ToPython(ModelToJson(r.model));
  d["brief_report"] = r.summary.BriefReport();
  d["full_report"] = r.summary.FullReport();
  d["out"] = out;
  return d;
}

py::dict Synthesize(const std::string& design_path, double rate_hz,
                    const std::string& discretization, const std::string& out) {
  synthesis::SynthesisResult r;
  Json config;
  {
    py::gil_scoped_release release;
    synthesis::Design design = synthesis::LoadDesign(design_path);
    if (rate_hz > 0.0) synthesis::OverrideRate(&design, rate_hz);
    if (!discretization.empty()) {
      if (!config::StringToDiscretization(discretization, &design.method)) {
        throw InputError("discretization: " + config::UnknownDiscretizationMessage(discretization));
      }
    }
    r = synthesis::Synthesize(design);
    if (!out.empty()) config::SaveControllerConfig(out, r.config);
    config = config::ControllerConfigToJson(r.config);
  }
  py::dict d;
  d["config"] = ToPython(config);
  d["content_hash"] = config.value("content_hash", std::string());
  d["full_report"] = r.FullReport();
  return d;
}

py::dict MesoTune(const py::dict& options, const std::string& out) {
  observer_tuning::MesoTuneOptions o;
  observer_tuning::EvaluationOptions e;
  for (const auto& [key, value] : options) {
    const std::string k = py::str(key);
    if (k == "seed") {
      o.seed = value.cast<uint64_t>();
    } else if (k == "max_phase_lag_deg") {
      o.max_phase_lag_deg = value.cast<double>();
    } else if (k == "max_gain_error_percent") {
      o.max_gain_error_percent = value.cast<double>();
    } else if (k == "max_standstill_noise_counts_per_s") {
      o.max_standstill_noise_counts_per_s = value.cast<double>();
    } else if (k == "min_decay_rate_rad_s") {
      o.min_decay_rate_rad_s = value.cast<double>();
    } else if (k == "no_worse_than_reference") {
      o.no_worse_than_reference = value.cast<bool>();
    } else if (k == "global_evaluations") {
      o.global_evaluations = value.cast<int>();
    } else if (k == "local_evaluations") {
      o.local_evaluations = value.cast<int>();
    } else if (k == "global_algorithm") {
      const std::string a = py::str(value);
      if (a != "crs2" && a != "direct") {
        throw InputError("global_algorithm: expected crs2 or direct, got '" + a + "'");
      }
      o.global_algorithm = a == "direct" ? observer_tuning::GlobalAlgorithm::kDirect
                                         : observer_tuning::GlobalAlgorithm::kCrs2;
    } else if (k == "rate_hz") {
      e.rate_hz = value.cast<double>();
    } else if (k == "counts_per_rev") {
      e.encoder.counts_per_rev = value.cast<double>();
    } else {
      throw InputError(
          "meso_tune: unknown option '" + k +
          "' (seed, max_phase_lag_deg, max_gain_error_percent, max_standstill_noise_counts_per_s, "
          "min_decay_rate_rad_s, no_worse_than_reference, global_evaluations, "
          "local_evaluations, global_algorithm, rate_hz, counts_per_rev)");
    }
  }
  e.seed = o.seed;  // as `vsds meso tune --seed`: the global stage and the encoder noise
  std::string why;
  if (!e.IsValid(&why)) throw InputError("meso_tune: " + why);
  Json file_json;
  std::string report;
  {
    py::gil_scoped_release release;
    const observer_tuning::EvaluationSet set(e);
    o.evaluation = set.options();
    const observer_tuning::MesoTuneSummary s = observer_tuning::TuneMeso(o, set);
    const observer_tuning::Comparison cmp = observer_tuning::CompareWithBaselines(s.params, set);
    const observer::MesoFile file = observer_tuning::TunedMesoFile(s, o, cmp);
    if (!out.empty()) observer::SaveMesoFile(out, file);
    file_json = observer::MesoFileToJson(file);
    report = s.FullReport() + "\n" + cmp.Table();
  }
  py::dict d;
  d["meso"] = ToPython(file_json);
  d["full_report"] = report;
  return d;
}

py::object Flutter(const std::string& scenario_path, double speed_min, double speed_max,
                   int points) {
  analysis::FlutterOptions o;
  if (speed_min > 0) o.speed_min_mps = speed_min;
  if (speed_max > 0) o.speed_max_mps = speed_max;
  if (points > 0) o.sweep_points = points;
  std::string why;
  if (!o.IsValid(&why)) throw InputError("flutter: " + why);
  std::string json;
  {
    py::gil_scoped_release release;
    const sim::Scenario scenario = sim::LoadScenario(scenario_path);
    json = analysis::FindFlutterBoundary(scenario, o).ToJson();
  }
  return ToPython(ParseJson(json, "flutter result"));
}

py::dict Run(const std::string& config, const std::string& scenario, const std::string& rig,
             const std::string& controller, double duration_s, uint64_t seed,
             const std::string& log, const std::string& summary) {
  bundle::RunOptions o;
  o.config_path = config;
  o.scenario_path = scenario;
  o.rig = rig;
  if (!control::StringToControllerKind(controller, &o.controller)) {
    throw InputError("controller: expected uie-lqg or lqg, got '" + controller + "'");
  }
  o.duration_s = duration_s;
  o.seed = seed;
  o.log_path = log;
  o.summary_path = summary;
  std::string why;
  if (!o.IsValid(&why)) throw InputError("run: " + why);
  bundle::RunReport r;
  {
    py::gil_scoped_release release;
    r = bundle::ExecuteRun(o);
  }
  py::dict d;
  d["summary"] = ToPython(bundle::RunSummaryToJson(r.summary));
  d["brief_report"] = r.BriefReport();
  d["final_state"] = r.final_state;
  d["fault"] = r.fault;
  return d;
}

py::dict Riccati(bool discrete, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                 const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R, const Eigen::MatrixXd& S,
                 const Eigen::MatrixXd& G) {
  riccati::RiccatiProblem p;
  p.A = A;
  p.B = B;
  p.Q = Q;
  p.R = R;
  p.S = S;
  p.G = G;
  riccati::RiccatiSummary s;
  Json json;
  {
    py::gil_scoped_release release;
    s = riccati::SolveRiccati(
        discrete ? riccati::RiccatiEquation::kDare : riccati::RiccatiEquation::kCare, p);
    json = riccati::RiccatiSummaryToJson(s);
  }
  py::dict d;
  d["X"] = Owned(std::move(s.X));
  d["K"] = Owned(std::move(s.K));
  d["closed_loop_poles"] = Owned(std::move(s.closed_loop_poles));
  d["residual_norm"] = s.residual_norm;
  d["relative_residual"] = s.relative_residual;
  d["condition_estimate"] = s.condition_estimate;
  d["message"] = s.message;
  d["json"] = ToPython(json);
  return d;
}

}  // namespace
}  // namespace vsds::python

PYBIND11_MODULE(_vsds, m) {
  using namespace vsds::python;
  m.doc() = "vsds: identification, synthesis and runs on NumPy arrays (see the package vsds)";
  static py::exception<vsds::Error> error(m, "Error");
  static py::exception<vsds::InputError> input_error(m, "InputError", error.ptr());
  static py::exception<vsds::ComputationError> computation_error(m, "ComputationError",
                                                                 error.ptr());
  // The most specific class first (pybind11 tries the translators last-registered first, and
  // register_exception_translator below runs before the ones py::exception registered).
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const vsds::InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const vsds::ComputationError& e) {
      PyErr_SetString(computation_error.ptr(), e.what());
    } catch (const vsds::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });
  m.def("load_log", &LoadLog, py::arg("path"), py::arg("input") = "u", py::arg("output") = "y",
        py::arg("time") = "t", py::arg("sample_time_s") = 0.0, py::arg("detrend") = "mean",
        py::arg("decimate") = 1);
  m.def("identify", &Identify, py::arg("flags"), py::arg("arrays") = std::vector<py::dict>(),
        py::arg("validation_arrays") = std::vector<py::dict>());
  m.def("synthesize", &Synthesize, py::arg("design_path"), py::arg("rate_hz") = 0.0,
        py::arg("discretization") = "", py::arg("out") = "");
  m.def("meso_tune", &MesoTune, py::arg("options"), py::arg("out") = "");
  m.def("flutter", &Flutter, py::arg("scenario"), py::arg("speed_min_mps") = 0.0,
        py::arg("speed_max_mps") = 0.0, py::arg("sweep_points") = 0);
  m.def("run", &Run, py::arg("config"), py::arg("scenario"), py::arg("rig"), py::arg("controller"),
        py::arg("duration_s"), py::arg("seed"), py::arg("log"), py::arg("summary"));
  m.def("riccati", &Riccati, py::arg("discrete"), py::arg("A"), py::arg("B"), py::arg("Q"),
        py::arg("R"), py::arg("S"), py::arg("G"));
}
