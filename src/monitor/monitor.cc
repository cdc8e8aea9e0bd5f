#include "monitor/monitor.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <future>
#include <sstream>

#include "common/concepts_json.h"
#include "common/error.h"
#include "common/log_metadata.h"
#include "common/text.h"
#include "ingest/log.h"
#include "monitor/page.h"
#include "runtime/safety.h"

// Last: httplib.h includes <resolv.h>, whose `_res` macro breaks Eigen's headers included after it.
#include <httplib.h>

namespace vsds::monitor {

namespace {

constexpr const char* kDofNames[2] = {"plunge", "pitch"};
constexpr const char* kDygraphsDir = "/usr/share/javascript/dygraphs/";

// LogRecord -> the sample columns (SampleColumns(), in order).
void FillSample(const runtime::LogRecord& r, double v[11]) {
  const double s[11] = {r.t_s,          r.q_measured[0],    r.q_measured[1],   r.measured[0],
                        r.reference[0], r.measured[1],      r.reference[1],    r.u_v[0],
                        r.u_v[1],       r.disturbance_v[0], r.disturbance_v[1]};
  for (int i = 0; i < 11; ++i) v[i] = s[i];
}

Json SampleToJson(const double v[11]) {
  Json a = Json::array();
  for (int i = 0; i < 11; ++i) a.push_back(FiniteOrNull(v[i]));
  return a;
}

void Refuse(httplib::Response& res, int status, const std::string& reason) {
  res.status = status;
  res.set_content(Json{{"error", reason}}.dump(), "application/json");
}

void Reply(httplib::Response& res, const Json& j) {
  res.status = 200;
  res.set_content(j.dump(), "application/json");
}

std::string ParamName(const ParamKey& k) {
  return std::string(kDofNames[k.dof]) + "." +
         (k.term < 0 ? std::string("damping") : "k" + std::to_string(k.term));
}

}  // namespace

Endpoint ParseEndpoint(const std::string& text, const std::string& what) {
  const size_t colon = text.rfind(':');
  Endpoint e;
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    throw InputError(what + ": expected ADDR:PORT (for example 127.0.0.1:8716), got '" + text +
                     "'");
  }
  e.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5 ||
      std::stoi(port) > 65535) {
    throw InputError(what + ": the port must be a number in [0, 65535], got '" + port + "'");
  }
  e.port = std::stoi(port);
  return e;
}

std::string ReadTokenFile(const std::string& path) {
  std::ifstream in(path);
  std::string token;
  if (!in || !std::getline(in, token)) throw InputError(path + ": cannot read the monitor token");
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) throw InputError(path + ": line 1: expected the monitor token");
  return token;
}

void WriteTokenFile(const std::string& path, const std::string& token) {
  ::unlink(path.c_str());  // a fresh file: never written through a planted link
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW, 0600);
  if (fd < 0) throw InputError(path + ": cannot create the token file: " + std::strerror(errno));
  const std::string line = token + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == ssize_t(line.size());
  ::close(fd);
  if (!ok) throw InputError(path + ": cannot write the token file");
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string NewToken() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof(bytes)) != 1) {
    throw ComputationError("monitor: the random source failed (OpenSSL RAND_bytes)");
  }
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (unsigned char b : bytes) {
    t.push_back(hex[b >> 4]);
    t.push_back(hex[b & 15]);
  }
  return t;
}

std::string ParseParamKey(const std::string& key, ParamKey* out) {
  const size_t dot = key.find('.');
  const std::string dof = key.substr(0, dot),
                    param = dot == std::string::npos ? "" : key.substr(dot + 1);
  ParamKey k;
  if (dof == "plunge") {
    k.dof = 0;
  } else if (dof == "pitch") {
    k.dof = 1;
  } else {
    return "'" + key + "': expected plunge.<param> or pitch.<param>";
  }
  if (param == "damping") {
    k.term = -1;
  } else if (param.size() == 2 && param[0] == 'k' && param[1] >= '0' &&
             param[1] < char('0' + VirtualLaw::kMaxTerms)) {
    k.term = param[1] - '0';
  } else {
    return "'" + key + "': expected the parameter damping or k0 ... k7 (stiffness_poly[i])";
  }
  *out = k;
  return "";
}

std::string ParseChangeRequest(const std::string& body, double default_ramp_s, ChangeRequest* out) {
  Json j;
  try {
    j = Json::parse(body);
  } catch (const std::exception& e) {
    return std::string("the body is not JSON: ") + e.what();
  }
  if (!j.is_object()) return "expected a JSON object {\"changes\": {...}, \"ramp_s\": ...}";
  for (const auto& [k, v] : j.items()) {
    if (k != "changes" && k != "ramp_s")
      return "unknown key '" + k + "' (expected changes, ramp_s)";
  }
  if (!j.contains("changes") || !j["changes"].is_object() || j["changes"].empty()) {
    return "key 'changes': expected an object of one or more \"dof.param\": number";
  }
  ChangeRequest r;
  r.ramp_s = default_ramp_s;
  if (j.contains("ramp_s")) {
    if (!j["ramp_s"].is_number() || !(j["ramp_s"].get<double>() >= 0) ||
        !(j["ramp_s"].get<double>() <= 60)) {
      return "key 'ramp_s': expected a number of seconds in [0, 60]";
    }
    r.ramp_s = j["ramp_s"].get<double>();
  }
  for (const auto& [k, v] : j["changes"].items()) {
    ParamKey key;
    const std::string problem = ParseParamKey(k, &key);
    if (!problem.empty()) return "key 'changes." + k + "': " + problem;
    if (!v.is_number() || !std::isfinite(v.get<double>())) {
      return "key 'changes." + k + "': expected a finite number";
    }
    r.values.emplace_back(key, v.get<double>());
  }
  *out = r;
  return "";
}

std::string ApplyChange(const ChangeRequest& request, const VirtualLaw current[2],
                        const LiveBounds bounds[2], VirtualLaw target[2]) {
  VirtualLaw t[2] = {current[0], current[1]};
  for (const auto& [key, value] : request.values) {
    const LiveBounds& b = bounds[key.dof];
    const LiveRange* range = &b.damping;
    if (key.term >= 0) {
      if (key.term >= b.terms) {
        return ParamName(key) + ": the config's live_bounds bound only k0 ... k" +
               std::to_string(b.terms - 1) + "; refused";
      }
      range = &b.stiffness[key.term];
    }
    if (!range->Contains(value)) {
      return ParamName(key) + " = " + FormatSignificant(value, 10) +
             " is outside the config's live_bounds [" + FormatSignificant(range->min, 10) + ", " +
             FormatSignificant(range->max, 10) + "]; refused (never clamped)";
    }
    if (key.term < 0) {
      t[key.dof].damping = value;
    } else {
      t[key.dof].stiffness_poly[key.term] = value;
      if (key.term >= t[key.dof].terms) t[key.dof].terms = key.term + 1;
    }
  }
  target[0] = t[0];
  target[1] = t[1];
  return "";
}

const std::vector<std::string>& SampleColumns() {
  static const std::vector<std::string> c = {"t",
                                             "h_m",
                                             "alpha_rad",
                                             "force_n",
                                             "ref_plunge_n",
                                             "torque_nm",
                                             "ref_pitch_nm",
                                             "u_plunge_v",
                                             "u_pitch_v",
                                             "d_hat_plunge_v",
                                             "d_hat_pitch_v"};
  return c;
}

bool MonitorOptions::IsValid(std::string* error) const {
  if (!(sample_rate_hz > 0) || !(publish_period_s > 0) || !(history_s >= 0) ||
      queue_capacity < 16 || !(default_ramp_s >= 0) || token.size() < 16) {
    *error = "monitor: sample rate, publish period > 0, queue >= 16, token of 16+ characters";
    return false;
  }
  return true;
}

Monitor::Monitor(const MonitorOptions& options)
    : options_(options), server_(std::make_unique<httplib::Server>()) {}

Monitor::~Monitor() { Stop(); }

std::string Monitor::Url() const {
  const std::string host = options_.endpoint.host.find(':') != std::string::npos
                               ? "[" + options_.endpoint.host + "]"
                               : options_.endpoint.host;
  return "http://" + host + ":" + std::to_string(port_) + "/?token=" + options_.token;
}

bool Monitor::Authorized(const std::string& token) const {
  return token.size() == options_.token.size() &&
         CRYPTO_memcmp(token.data(), options_.token.data(), token.size()) == 0;
}

void Monitor::AttachLive(const LiveControls& controls) {
  std::lock_guard<std::mutex> lock(mu_);
  controls_ = controls;
  mode_ = "live";
}

void Monitor::OnRunStart(const runtime::LiveRunInfo& info) {
  std::lock_guard<std::mutex> lock(mu_);
  metadata_ = Json::object();
  for (const auto& [k, v] : info.metadata) metadata_[k] = v;
  rate_hz_ = info.rate_hz;
  for (int i = 0; i < 2; ++i) {
    target_[i] = info.laws[i];
    bounds_[i] = info.live_bounds[i];
  }
  max_changes_ = info.max_live_changes;
  log_ = info.log;
  decimation_ = uint64_t(std::max(1.0, std::round(info.rate_hz / options_.sample_rate_hz)));
}

void Monitor::OnRecord(const runtime::LogRecord& r) noexcept {
  std::lock_guard<std::mutex> lock(mu_);
  ++counters_.records_seen;
  // Read here, on the writer thread: the log writer is alive while its thread hands records over.
  if (log_ != nullptr) records_dropped_ = log_->dropped();
  step_ns_.Add(r.step_ns);
  if (r.wake_latency_ns > 0) wake_ns_.Add(r.wake_latency_ns);
  last_ = r;
  have_last_ = true;
  if (r.live_change != last_change_seen_) {
    last_change_seen_ = r.live_change;
    for (Json& c : changes_) {
      if (c["id"].get<int64_t>() == r.live_change) c["t_s"] = r.t_s;
    }
  }
  if ((counters_.records_seen - 1) % decimation_ != 0) return;
  Sample s;
  FillSample(r, s.v);
  if (queue_.size() >= options_.queue_capacity) {
    ++counters_.samples_dropped;
    return;
  }
  queue_.push_back(s);
  ++counters_.samples_queued;
}

void Monitor::OnRunEnd(const Json& summary) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    finished_ = true;
    summary_ = summary;
  }
  cv_.notify_all();
}

MonitorCounters Monitor::counters() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counters_;
}

Json Monitor::InfoJson() const {
  Json laws = Json::object(), bounds = Json::object();
  for (int i = 0; i < 2; ++i) {
    laws[kDofNames[i]] = VirtualLawToJson(target_[i]);
    Json k = Json::array();
    for (int t = 0; t < bounds_[i].terms; ++t)
      k.push_back({bounds_[i].stiffness[t].min, bounds_[i].stiffness[t].max});
    bounds[kDofNames[i]] = {{"stiffness_poly", k},
                            {"damping", {bounds_[i].damping.min, bounds_[i].damping.max}}};
  }
  return Json{{"mode", mode_},
              {"metadata", metadata_},
              {"rate_hz", rate_hz_},
              {"sample_rate_hz", options_.sample_rate_hz},
              {"columns", SampleColumns()},
              {"laws", laws},
              {"live_bounds", bounds},
              {"default_ramp_s", options_.default_ramp_s}};
}

Json Monitor::StateJson() const {
  Json s = Json::object();
  s["finished"] = finished_;
  if (have_last_) {
    const auto state = runtime::SafetyState(last_.state);
    const auto fault = runtime::FaultReason(last_.fault);
    s["t_s"] = last_.t_s;
    s["state"] = runtime::SafetyStateName(state);
    s["fault"] = runtime::FaultReasonName(fault);
    s["stop_path"] =
        state == runtime::SafetyState::kFault ? "zero_and_brake"
        : (state == runtime::SafetyState::kStopping || state == runtime::SafetyState::kRestrained ||
           state == runtime::SafetyState::kReleasing ||
           (state == runtime::SafetyState::kSafe && last_.t_s > 0))
            ? "restrain"
            : "none";
    s["airspeed_mps"] = FiniteOrNull(last_.airspeed_mps);
    s["overruns"] = last_.overruns;
    s["law_scale"] = last_.law_scale;
    s["restrain_scale"] = last_.restrain_scale;
    s["brake"] = last_.brake;
    s["live_change"] = last_.live_change;
  }
  s["step_ns"] = {{"p50", step_ns_.Percentile(0.5)},
                  {"p99", step_ns_.Percentile(0.99)},
                  {"max", step_ns_.max_ns()}};
  s["wake_latency_ns"] = {{"p50", wake_ns_.Percentile(0.5)},
                          {"p99", wake_ns_.Percentile(0.99)},
                          {"max", wake_ns_.max_ns()}};
  s["records_written"] = counters_.records_seen;
  s["records_dropped"] = records_dropped_;
  s["samples_dropped"] = counters_.samples_dropped;
  s["changes"] = changes_;
  s["laws"] = {{"plunge", VirtualLawToJson(target_[0])}, {"pitch", VirtualLawToJson(target_[1])}};
  if (finished_) s["summary"] = summary_;
  return s;
}

void Monitor::Publisher() {
  const auto period = std::chrono::duration<double>(options_.publish_period_s);
  const size_t history_max = size_t(options_.history_s * options_.sample_rate_hz) + 1;
  while (!stopping_.load()) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, period, [&] { return stopping_.load(); });
    if (stopping_.load()) break;
    if (mode_ != "live") continue;
    Json samples = Json::array();
    for (const Sample& s : queue_) {
      samples.push_back(SampleToJson(s.v));
      history_.push_back(s);
    }
    queue_.clear();
    while (history_.size() > history_max) history_.pop_front();
    const std::string msg =
        "event: update\ndata: " + Json{{"samples", samples}, {"state", StateJson()}}.dump() +
        "\n\n";
    messages_.emplace_back(next_message_++, msg);
    while (messages_.size() > 64) messages_.pop_front();
    lock.unlock();
    cv_.notify_all();
  }
}

// The page, its charting library (Debian's libjs-dygraphs, no internet needed) and the read-only
// API: info, state, a finished log (vsds view) and the live stream (Server-Sent Events).
void Monitor::ReadRoutes() {
  httplib::Server& s = *server_;
  s.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(PageHtml(), "text/html; charset=utf-8");
  });
  for (const char* file : {"dygraph.min.js", "dygraph.min.css"}) {
    const std::string name = file;
    s.Get("/" + name, [name](const httplib::Request&, httplib::Response& res) {
      std::ifstream in(std::string(kDygraphsDir) + name, std::ios::binary);
      if (!in) {
        Refuse(res, 404,
               std::string(kDygraphsDir) + name + " not found (Debian package libjs-dygraphs)");
        return;
      }
      std::ostringstream b;
      b << in.rdbuf();
      res.set_content(
          b.str(), name.find(".js") != std::string::npos ? "application/javascript" : "text/css");
    });
  }
  s.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lock(mu_);
    Reply(res, InfoJson());
  });
  s.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lock(mu_);
    Reply(res, StateJson());
  });
  s.Get("/api/log", [this](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lock(mu_);
    if (mode_ != "view") return Refuse(res, 404, "no finished log here (this is a live run)");
    Reply(res, log_json_);
  });
  s.Get("/api/stream", [this](const httplib::Request&, httplib::Response& res) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (mode_ != "live") return Refuse(res, 404, "no live run here (vsds view serves /api/log)");
    }
    auto next = std::make_shared<uint64_t>(0);
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, next](size_t, httplib::DataSink& sink) { return StreamChunk(next.get(), sink); },
        [this](bool) {
          std::lock_guard<std::mutex> lock(mu_);
          if (counters_.stream_clients > 0) --counters_.stream_clients;
        });
  });
}

// One chunk of a client's event stream: its history first, then every message from `*next` on
// (a keep-alive comment after a quiet second). False ends the stream (the monitor stops).
bool Monitor::StreamChunk(uint64_t* next, httplib::DataSink& sink) {
  std::unique_lock<std::mutex> lock(mu_);
  if (*next == 0) {  // a new client: the history first
    ++counters_.stream_clients;
    Json samples = Json::array();
    for (const Sample& h : history_) samples.push_back(SampleToJson(h.v));
    const std::string msg =
        "event: update\ndata: " + Json{{"samples", samples}, {"state", StateJson()}}.dump() +
        "\n\n";
    *next = next_message_;
    lock.unlock();
    return sink.write(msg.data(), msg.size());
  }
  cv_.wait_for(lock, std::chrono::seconds(1), [&] {
    return stopping_.load() || (!messages_.empty() && messages_.back().first >= *next);
  });
  if (stopping_.load()) return false;
  std::string out;
  for (const auto& [seq, msg] : messages_) {
    if (seq >= *next) out += msg;
  }
  if (!messages_.empty()) *next = messages_.back().first + 1;
  lock.unlock();
  if (out.empty()) out = ": keep-alive\n\n";
  return sink.write(out.data(), out.size());
}

// A control request carries the run's token (401 without, 403 when wrong).
bool Monitor::AuthorizedRequest(const httplib::Request& req, httplib::Response& res) const {
  if (!req.has_header("X-Vsds-Token")) {
    Refuse(res, 401, "missing X-Vsds-Token header (the run's token, printed by vsds run)");
    return false;
  }
  if (!Authorized(req.get_header_value("X-Vsds-Token"))) {
    Refuse(res, 403, "wrong token");
    return false;
  }
  return true;
}

// Controls act on a live run that has not ended (409 otherwise). mu_ held.
bool Monitor::LiveAndRunning(httplib::Response& res) const {
  if (mode_ != "live") {
    Refuse(res, 409, "a finished log cannot be changed (vsds view)");
    return false;
  }
  if (finished_) {
    Refuse(res, 409, "the run has ended");
    return false;
  }
  return true;
}

// POST /api/set: a live change of the virtual law, refused with a reason unless the run is
// RUNNING, the request parses, and every value is within the config's bounds; then published to
// the loop's single-writer slot and recorded.
void Monitor::HandleSet(const httplib::Request& req, httplib::Response& res) {
  if (!AuthorizedRequest(req, res)) return;
  std::unique_lock<std::mutex> lock(mu_);
  if (!LiveAndRunning(res)) return;
  auto refuse = [&](int status, const std::string& reason) {
    ++counters_.changes_refused;
    Refuse(res, status, reason);
  };
  if (controls_.slot == nullptr) return refuse(409, "this run takes no live changes");
  if (have_last_ && runtime::SafetyState(last_.state) != runtime::SafetyState::kRunning) {
    return refuse(409, std::string("the run is ") +
                           runtime::SafetyStateName(runtime::SafetyState(last_.state)) +
                           ": the virtual law is changed only while RUNNING");
  }
  if (counters_.changes_accepted >= max_changes_) {
    return refuse(
        409, "this run records at most " + std::to_string(max_changes_) + " live changes; refused");
  }
  ChangeRequest request;
  std::string problem = ParseChangeRequest(req.body, options_.default_ramp_s, &request);
  if (!problem.empty()) return refuse(400, problem);
  runtime::LawChange change;
  problem = ApplyChange(request, target_, bounds_, change.target);
  if (!problem.empty()) return refuse(422, problem);
  change.id = counters_.changes_accepted + 1;
  change.ramp_s = request.ramp_s;
  // The loop takes a published change within one period; the previous one first.
  bool published = false;
  for (int i = 0; i < 200 && !(published = controls_.slot->TryPublish(change)); ++i) {
    lock.unlock();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    lock.lock();
    if (finished_) break;
  }
  if (!published) return refuse(503, "the loop has not taken the previous change; try again");
  ++counters_.changes_accepted;
  target_[0] = change.target[0];
  target_[1] = change.target[1];
  Json set = Json::object();
  for (const auto& [key, value] : request.values) set[ParamName(key)] = value;
  Json c{{"id", change.id},
         {"set", set},
         {"ramp_s", change.ramp_s},
         {"t_s", nullptr},
         {"plunge", VirtualLawToJson(change.target[0])},
         {"pitch", VirtualLawToJson(change.target[1])}};
  changes_.push_back(c);
  Reply(res, c);
}

// The control API: live changes, the operator stop and the wind-off confirmation.
void Monitor::ControlRoutes() {
  httplib::Server& s = *server_;
  s.Post("/api/set",
         [this](const httplib::Request& req, httplib::Response& res) { HandleSet(req, res); });
  // A one-shot flag the loop polls, behind the token and a live, unfinished run.
  auto flag_route = [this](const char* path, std::atomic<bool>* LiveControls::*flag,
                           const char* absent, Json reply) {
    server_->Post(path,
                  [this, flag, absent, reply](const httplib::Request& req, httplib::Response& res) {
                    if (!AuthorizedRequest(req, res)) return;
                    std::lock_guard<std::mutex> lock(mu_);
                    if (!LiveAndRunning(res)) return;
                    if (controls_.*flag == nullptr) return Refuse(res, 409, absent);
                    (controls_.*flag)->store(true);
                    Reply(res, reply);
                  });
  };
  flag_route("/api/stop", &LiveControls::stop, "this run has no operator stop",
             Json{{"stop", "requested"}});
  flag_route("/api/wind_off", &LiveControls::wind_off, "this run has no wind-off input",
             Json{{"wind_off", "confirmed"}});
}

void Monitor::Routes() {
  ReadRoutes();
  ControlRoutes();
}

bool Monitor::Start(std::string* error) {
  if (!options_.IsValid(error)) return false;
  Routes();
  server_->set_read_timeout(5);
  server_->set_write_timeout(5);
  if (options_.endpoint.port == 0) {
    port_ = server_->bind_to_any_port(options_.endpoint.host);
    if (port_ <= 0) {
      *error = "monitor: cannot bind " + options_.endpoint.ToString();
      return false;
    }
  } else {
    if (!server_->bind_to_port(options_.endpoint.host.c_str(), options_.endpoint.port)) {
      *error = "monitor: cannot bind " + options_.endpoint.ToString() +
               " (in use, or not an address "
               "of this host)";
      return false;
    }
    port_ = options_.endpoint.port;
  }
  // The HTTP worker pool is created by the listener thread and inherits its place. Start returns
  // once both threads have taken their place (off the loop's CPU, nicer), so no thread of the
  // monitor shares the loop's CPU even for its first instant (a thread is scheduled, and visible
  // in /proc, before it runs its first line).
  std::promise<void> server_placed, publisher_placed;
  std::future<void> server_ready = server_placed.get_future();
  std::future<void> publisher_ready = publisher_placed.get_future();
  server_thread_ = std::thread([this, placed = std::move(server_placed)]() mutable {
    runtime::ConfineHousekeepingThread(options_.housekeeping);
    placed.set_value();
    server_->listen_after_bind();
  });
  publisher_thread_ = std::thread([this, placed = std::move(publisher_placed)]() mutable {
    runtime::ConfineHousekeepingThread(options_.housekeeping);
    placed.set_value();
    Publisher();
  });
  server_ready.wait();
  publisher_ready.wait();
  return true;
}

void Monitor::Stop() {
  stopping_.store(true);
  cv_.notify_all();
  if (publisher_thread_.joinable()) publisher_thread_.join();
  if (server_thread_.joinable()) {
    server_->stop();
    server_thread_.join();
  }
}

void Monitor::LoadFinishedLog(const std::string& path) {
  // The run log through ingest's reader (its checks, line numbers and messages); the timing
  // columns, when present, give the same histograms as the run's summary.
  const ingest::LogTable log = ingest::LoadLogColumns(path, SampleColumns(), ingest::LogSelection(),
                                                      {"step_ns", "wake_latency_ns", "overruns"});
  Json meta = Json::object(), events = Json::array();
  for (const auto& [key, value] : log.metadata) meta[key] = value;
  for (const auto& [key, value] : log.trailer) {
    if (key != "live_change") {
      meta[key] = value;
      continue;
    }
    try {
      events.push_back(Json::parse(value));
    } catch (const std::exception& e) {
      throw InputError(path + ": metadata 'live_change': not JSON (" + e.what() + ")");
    }
  }
  if (meta.value("format", "") != "vsds.runlog/1") {
    throw InputError(path + ": key 'format': expected vsds.runlog/1");
  }
  runtime::DurationHistogram step_ns, wake_ns;
  double overruns = 0;
  const size_t n = log.at("t").size();
  if (log.has("step_ns")) {
    for (double v : log.at("step_ns")) step_ns.Add(v);
  }
  if (log.has("wake_latency_ns")) {
    for (double v : log.at("wake_latency_ns"))
      if (v > 0) wake_ns.Add(v);
  }
  if (log.has("overruns") && n > 0) overruns = log.at("overruns").back();
  std::vector<const std::vector<double>*> columns;
  for (const std::string& c : SampleColumns()) columns.push_back(&log.at(c));
  // At most ~20000 points per series on the page: every Nth row (zooming shows the kept ones).
  const size_t step = n / 20000 + 1;
  Json samples = Json::array();
  for (size_t k = 0; k < n; k += step) {
    Json a = Json::array();
    for (const std::vector<double>* c : columns) a.push_back(FiniteOrNull((*c)[k]));
    samples.push_back(a);
  }
  std::lock_guard<std::mutex> lock(mu_);
  mode_ = "view";
  metadata_ = meta;
  const Json timing{{"step_ns",
                     {{"p50", step_ns.Percentile(0.5)},
                      {"p99", step_ns.Percentile(0.99)},
                      {"max", step_ns.max_ns()}}},
                    {"wake_latency_ns",
                     {{"p50", wake_ns.Percentile(0.5)},
                      {"p99", wake_ns.Percentile(0.99)},
                      {"max", wake_ns.max_ns()}}},
                    {"overruns", overruns}};
  log_json_ =
      Json{{"path", path},  {"columns", SampleColumns()}, {"samples", samples}, {"rows", n},
           {"every", step}, {"events", events},           {"metadata", meta},   {"timing", timing}};
}

}  // namespace vsds::monitor
