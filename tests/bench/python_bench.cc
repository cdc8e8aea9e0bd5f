// The Python module's overhead (issue 17): `vsds.identify` called from Python on the 200 000-sample
// chirp (`vsds chirp --dof plunge`, 20 s at 10 kHz) against the CLI's own time for the same
// identification (`vsds identify --log ... --order 2 --out ...`, the process from spawn to exit).
// Each iteration runs both, back to back, so that the machine's load weighs on both alike; the
// Python side is timed inside the interpreter (vsds already imported: the cost of the call, which
// also writes the model file like the CLI). Target: overhead_percent <= 5. The manual time is the
// Python call's; the counters give both means, the overhead and the Python process's total time
// (interpreter start and imports included) for reference.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "testing/test_paths.h"

extern char** environ;

namespace {

// Runs argv with `env_extra` added to the environment; returns stdout; throws on failure.
std::string Spawn(std::vector<std::string> argv, const std::vector<std::string>& env_extra,
                  const std::string& dir) {
  const std::string out = dir + "/stdout";
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  std::vector<std::string> env_store(env_extra);
  for (char** e = environ; *e != nullptr; ++e) env_store.emplace_back(*e);
  std::vector<char*> env;
  for (auto& e : env_store) env.push_back(e.data());
  env.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot spawn " + argv[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(argv[0] + " failed");
  }
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

void BM_PythonIdentifyVsCli200k(benchmark::State& state) {
  if (!std::ifstream(std::string(VSDS_PYTHON_DIR) + "/vsds/__init__.py")) {
    state.SkipWithError("the Python module is not built (pybind11-dev and python3-dev missing)");
    return;
  }
  const std::string dir = vsds::testing::MakeTempDir("python_bench");
  const std::string log = dir + "/chirp200k.csv";
  Spawn({VSDS_BINARY, "chirp", "--rig", "sim", "--dof", "plunge", "--out", log}, {}, dir);
  const std::vector<std::string> env = {std::string("PYTHONPATH=") + VSDS_PYTHON_DIR};
  const std::string script =
      "import sys, time, vsds\n"
      "t = time.perf_counter()\n"
      "vsds.identify(sys.argv[1], order=2, out=sys.argv[2])\n"
      "print(repr(time.perf_counter() - t))\n";
  double cli_total = 0, py_total = 0, py_process_total = 0;
  for (auto _ : state) {
    const auto c0 = std::chrono::steady_clock::now();
    Spawn({VSDS_BINARY, "identify", "--log", log, "--order", "2", "--out", dir + "/cli.json"}, {},
          dir);
    const auto c1 = std::chrono::steady_clock::now();
    const std::string printed =
        Spawn({"/usr/bin/python3", "-c", script, log, dir + "/py.json"}, env, dir);
    const auto c2 = std::chrono::steady_clock::now();
    const double call = std::stod(printed);
    cli_total += Seconds(c0, c1);
    py_total += call;
    py_process_total += Seconds(c1, c2);
    state.SetIterationTime(call);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["cli_s"] = cli_total / n;
  state.counters["python_call_s"] = py_total / n;
  state.counters["python_process_s"] = py_process_total / n;
  state.counters["overhead_percent"] = 100.0 * (py_total / cli_total - 1.0);
}
// Each iteration is about two identifications of a second each: five pairs.
BENCHMARK(BM_PythonIdentifyVsCli200k)
    ->Iterations(5)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
