// vsds set: change the virtual law of a live run (vsds run --monitor) through its monitor.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/json_io.h"
#include "monitor/monitor.h"

// Last: httplib.h includes <resolv.h>, whose `_res` macro breaks Eigen's headers included after it.
#include <httplib.h>

namespace vsds::cli {
namespace {

struct SetOptions {
  std::string endpoint;
  std::string token, token_file;
  double ramp_s = -1;  // < 0: the run's --ramp
  std::vector<std::string> assignments;
};

// "plunge.damping=15" -> ("plunge.damping", 15); InputError naming the argument otherwise.
std::pair<std::string, double> ParseAssignment(const std::string& a) {
  const size_t eq = a.find('=');
  if (eq == std::string::npos) throw InputError("vsds set: '" + a + "': expected DOF.PARAM=VALUE");
  const std::string key = a.substr(0, eq), value = a.substr(eq + 1);
  monitor::ParamKey k;
  const std::string problem = monitor::ParseParamKey(key, &k);
  if (!problem.empty()) throw InputError("vsds set: " + problem);
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0' || !std::isfinite(v)) {
    throw InputError("vsds set: '" + a + "': the value must be a finite number");
  }
  return {key, v};
}

void AddSetCommand(CLI::App& app, const char* name, const char* purpose) {
  auto o = std::make_shared<SetOptions>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--monitor", o->endpoint, "The run's monitor, ADDR:PORT (vsds run --monitor)")
      ->required();
  sub->add_option("--token", o->token, "The run's token (printed by vsds run --monitor)");
  sub->add_option(
      "--token-file", o->token_file,
      "File holding the token (vsds run --monitor-token-file); else $VSDS_MONITOR_TOKEN");
  sub->add_option("--ramp", o->ramp_s, "Ramp length in s (default: the run's --ramp)")
      ->check(CLI::Range(0.0, 60.0));
  sub->add_option("assignments", o->assignments,
                  "DOF.PARAM=VALUE ..., PARAM damping or k0 ... k7 (stiffness_poly[i]), e.g. "
                  "plunge.damping=15")
      ->required();
  sub->callback([o]() {
    const monitor::Endpoint e = monitor::ParseEndpoint(o->endpoint, "--monitor");
    std::string token = o->token;
    if (token.empty() && !o->token_file.empty()) token = monitor::ReadTokenFile(o->token_file);
    if (token.empty() && std::getenv("VSDS_MONITOR_TOKEN") != nullptr) {
      token = std::getenv("VSDS_MONITOR_TOKEN");
    }
    if (token.empty()) {
      throw InputError(
          "vsds set: the run's token is needed: --token, --token-file or "
          "$VSDS_MONITOR_TOKEN");
    }
    Json changes = Json::object();
    for (const std::string& a : o->assignments) {
      const auto [key, value] = ParseAssignment(a);
      changes[key] = value;
    }
    Json body{{"changes", changes}};
    if (o->ramp_s >= 0) body["ramp_s"] = o->ramp_s;
    httplib::Client client(e.host, e.port);
    client.set_connection_timeout(5);
    client.set_read_timeout(10);
    const auto res =
        client.Post("/api/set", {{"X-Vsds-Token", token}}, body.dump(), "application/json");
    if (!res) {
      throw InputError("vsds set: no monitor at " + e.ToString() + " (" +
                       httplib::to_string(res.error()) + ")");
    }
    Json answer;
    try {
      answer = Json::parse(res->body);
    } catch (const std::exception&) {
      throw ComputationError("vsds set: " + e.ToString() + " answered " +
                             std::to_string(res->status) + " with no JSON");
    }
    if (res->status != 200) {
      throw InputError("vsds set: refused (" + std::to_string(res->status) +
                       "): " + answer.value("error", std::string("no reason given")));
    }
    std::printf("change %s accepted: %s\n", answer["id"].dump().c_str(),
                answer["set"].dump().c_str());
  });
}

const CommandRegistration kRegistration{"set", &AddSetCommand};

}  // namespace
}  // namespace vsds::cli
