#pragma once
// Rig backends by name, like ros2_control's hardware plugins: the runtime sees RigBackend and this
// registry, nothing else. Each backend lives in its own file and exports one BackendEntry (its
// name or URL prefix, its usage, a line of help and its factory); a program lists the entries it
// offers in ONE place (src/bundle/backends.cc for `vsds run`), and the CLI help, the options check
// and the README's table all read that list.
//
// NOT real-time: factories run before the loop starts (they may allocate, block and throw).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "runtime/rig_backend.h"

namespace vsds::runtime {

// What a factory may use to build its backend. Generic: backend-specific settings come from the
// rig spec itself (a URL, a config file named after the prefix) or from the named files.
struct BackendRequest {
  std::string spec;             // the --rig value: "sim", "udp://127.0.0.1:5555", "comedi:c.json"
  double rate_hz = 10000;       // loop rate
  bool realtime = false;        // real-time loop (backends must then never block in Read())
  double read_timeout_s = 0;    // lock-step: how long Read() may wait for a sample (0 = never)
  double max_run_time_s = 0;    // upper bound of the loop's time (precomputed backends size on it)
  uint64_t seed = 1;            // noise seed of simulated backends
  std::string scenario_path;    // vsds.scenario/1 of the run (simulated backends: airfoil, state)
  std::string rig_params_path;  // vsds.rig/1 for simulated backends; "" = the default
  // The config's voltage limits [plunge, pitch]: a remote rig range-checks commands against them.
  double voltage_max_v[2] = {10, 10};
};

using BackendFactory = std::function<std::unique_ptr<RigBackend>(const BackendRequest&)>;

struct BackendEntry {
  // Exact name ("sim"), or, when it contains ':', a prefix ("udp://", "comedi:") that the rest of
  // the spec follows.
  std::string name;
  std::string usage;  // how --rig spells it: "sim", "udp://HOST:PORT", "comedi:CONFIG.json"
  std::string help;   // one line for `vsds run --help` and the README table
  BackendFactory factory;

  bool is_prefix() const;
  bool Matches(const std::string& spec) const;
};

class BackendRegistry {
 public:
  // std::logic_error for an empty name, a missing factory or a name already registered.
  void Add(BackendEntry entry);
  // The entry the spec names, or nullptr.
  const BackendEntry* Find(const std::string& spec) const;
  // InputError "--rig 'X': expected sim, ideal, udp://HOST:PORT or comedi:CONFIG.json" for an
  // unknown spec; whatever the factory throws otherwise.
  std::unique_ptr<RigBackend> Create(const BackendRequest& request) const;
  // "" when the spec names a backend, otherwise the InputError text above (for options checks).
  std::string Check(const std::string& spec) const;
  // "sim, ideal, udp://HOST:PORT or comedi:CONFIG.json".
  std::string UsageList() const;
  // One "  usage  help" line per backend (CLI help).
  std::string HelpText() const;
  // The README table: "| `--rig` | backend |" rows.
  std::string MarkdownTable() const;
  const std::vector<BackendEntry>& entries() const { return entries_; }

 private:
  std::vector<BackendEntry> entries_;
};

}  // namespace vsds::runtime
