#pragma once
// The live monitor of a run (`vsds run --monitor`) and the viewer of a finished log (`vsds view`):
// an HTTP server (cpp-httplib) on its own threads, loopback by default, serving one page
// (page.cc; dygraphs from Debian's libjs-dygraphs), a Server-Sent-Events stream of decimated
// samples and of the run's state, and the operator's POST endpoints (README.md):
//
//   GET  /                 the page            GET /api/info    the run: metadata, laws, bounds
//   GET  /api/stream       SSE: "samples" and "state" events (live runs)
//   GET  /api/log          the finished log's samples and live changes (vsds view)
//   POST /api/set          {"changes": {"plunge.damping": 15, ...}, "ramp_s": 0.5}
//   POST /api/stop         the operator's stop (into the restrain law, held until the wind is off)
//   POST /api/wind_off     the operator confirms the wind is off (the restrained airfoil is
//   released)
//
// Every POST needs the run's token in the X-Vsds-Token header (a per-run random token printed on
// stderr; the page takes it from its URL). A refused request gets a 4xx with {"error": reason} and
// changes nothing.
//
// The monitor sees only the non-real-time side of a run: the log writer thread hands it every
// record (runtime::RecordTap); it keeps the timing statistics and every Nth record (the sample
// rate) in a bounded queue whose overflow is counted, never waited for. Changes reach the loop
// through the lock-free runtime::ParamSlot. The loop never waits for the monitor.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/json_io.h"
#include "runtime/log_writer.h"
#include "runtime/param_slot.h"
#include "runtime/timing.h"

namespace httplib {
class Server;
class DataSink;
struct Request;
struct Response;
}  // namespace httplib

namespace vsds::monitor {

struct Endpoint {
  std::string host = "127.0.0.1";
  int port = 8716;
  std::string ToString() const { return host + ":" + std::to_string(port); }
};
// "ADDR:PORT" (PORT 0: any free port). Throws InputError naming `what`.
Endpoint ParseEndpoint(const std::string& text, const std::string& what);
// True for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopback(const std::string& host);

// The token file (`vsds run --monitor-token-file`, `vsds set --token-file`): the first line.
// ReadTokenFile throws InputError naming the file; WriteTokenFile creates it afresh, mode 0600.
std::string ReadTokenFile(const std::string& path);
void WriteTokenFile(const std::string& path, const std::string& token);

// 128 random bits as 32 hex digits (OpenSSL RAND_bytes). Throws ComputationError when the random
// source fails.
std::string NewToken();

// One live parameter: "plunge.damping", "pitch.k0" ... "pitch.k7" (stiffness_poly[i]).
struct ParamKey {
  int dof = 0;    // 0 plunge, 1 pitch
  int term = -1;  // stiffness_poly index; -1: damping
};
// Empty when `key` names a parameter (then *out set); otherwise why not.
std::string ParseParamKey(const std::string& key, ParamKey* out);

// What a change request sets (one or more parameters and the ramp length).
struct ChangeRequest {
  std::vector<std::pair<ParamKey, double>> values;
  double ramp_s = 0.5;
};
// Parses the /api/set body. Empty when valid (then *out set), otherwise the reason.
std::string ParseChangeRequest(const std::string& body, double default_ramp_s, ChangeRequest* out);
// The target laws of `request` applied to `current`, checked against `bounds`: empty when every
// value lies inside its bound (then *target set), otherwise the reason (nothing is clamped).
std::string ApplyChange(const ChangeRequest& request, const VirtualLaw current[2],
                        const LiveBounds bounds[2], VirtualLaw target[2]);

// The columns of a sample on the stream and in /api/log, in order (run-log column names).
const std::vector<std::string>& SampleColumns();

struct MonitorOptions {
  Endpoint endpoint;
  std::string token;              // required on every POST
  double sample_rate_hz = 200;    // decimated samples on the stream
  size_t queue_capacity = 8192;   // samples between the writer thread and the publisher
  double publish_period_s = 0.1;  // one SSE message per this
  double history_s = 120;         // samples a newly connected page receives first
  double default_ramp_s = 0.5;    // ramp of a change that names none
  // The server's threads (its listener, HTTP workers, publisher) beside a real-time loop:
  // bundle::RunOptions::Housekeeping() of the run it serves.
  runtime::HousekeepingOptions housekeeping;
  bool IsValid(std::string* error) const;
};

// The live run's controls (not owned; they outlive the monitor's server).
struct LiveControls {
  runtime::ParamSlot* slot = nullptr;
  std::atomic<bool>* stop = nullptr;
  std::atomic<bool>* wind_off = nullptr;
};

// Counters of the monitor itself (the page and the bench show them).
struct MonitorCounters {
  uint64_t records_seen = 0;     // records the writer thread handed over
  uint64_t samples_queued = 0;   // decimated samples accepted into the queue
  uint64_t samples_dropped = 0;  // queue full: dropped, counted
  uint64_t changes_accepted = 0, changes_refused = 0;
  uint64_t stream_clients = 0;  // SSE clients connected now
};

class Monitor : public runtime::RecordTap {
 public:
  explicit Monitor(const MonitorOptions& options);
  ~Monitor() override;
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  // Binds and starts serving (own threads). False with the reason when the address cannot be
  // bound. port() is the bound port (useful with port 0).
  bool Start(std::string* error);
  void Stop();
  int port() const noexcept { return port_; }
  // http://HOST:PORT/?token=TOKEN
  std::string Url() const;

  // Live mode. Before the run: the controls; then, from the run's on_start, what it runs.
  void AttachLive(const LiveControls& controls);
  void OnRunStart(const runtime::LiveRunInfo& info);
  void OnRecord(const runtime::LogRecord& record) noexcept override;  // the log writer thread
  // After the run: its final state and summary (shown by the page; POSTs are refused from now on).
  void OnRunEnd(const Json& summary);

  // View mode: a finished run log (CSV). Throws InputError naming the file and line.
  void LoadFinishedLog(const std::string& path);

  MonitorCounters counters() const;

 private:
  struct Sample {
    double v[11];
  };
  void Routes();
  void ReadRoutes();
  void ControlRoutes();
  bool StreamChunk(uint64_t* next, httplib::DataSink& sink);
  bool AuthorizedRequest(const httplib::Request& req, httplib::Response& res) const;
  bool LiveAndRunning(httplib::Response& res) const;  // mu_ held
  void HandleSet(const httplib::Request& req, httplib::Response& res);
  void Publisher();
  Json StateJson() const;  // mu_ held
  Json InfoJson() const;   // mu_ held
  bool Authorized(const std::string& token) const;

  MonitorOptions options_;
  std::unique_ptr<httplib::Server> server_;
  std::thread server_thread_, publisher_thread_;
  int port_ = 0;
  std::atomic<bool> stopping_{false};

  mutable std::mutex mu_;
  std::condition_variable cv_;
  // Run description.
  std::string mode_ = "idle";  // "live" | "view"
  Json metadata_ = Json::object();
  double rate_hz_ = 0;
  LiveControls controls_;
  const runtime::LogWriter* log_ = nullptr;  // the run's; read only on its writer thread
  uint64_t records_dropped_ = 0;             // by the loop's ring, as of the last record
  VirtualLaw target_[2];  // the laws the last accepted change sets (the writer's copy)
  LiveBounds bounds_[2];
  size_t max_changes_ = 0;
  bool finished_ = false;
  Json summary_ = nullptr;
  Json changes_ = Json::array();  // accepted: id, request time, target, loop time once taken
  // Writer-thread side (under mu_).
  runtime::LogRecord last_;
  bool have_last_ = false;
  runtime::DurationHistogram step_ns_, wake_ns_;
  uint64_t decimation_ = 1;
  int64_t last_change_seen_ = 0;
  std::deque<Sample> queue_;
  std::deque<Sample> history_;
  MonitorCounters counters_;
  // Published SSE messages: (sequence, text); the last few for slow clients.
  std::deque<std::pair<uint64_t, std::string>> messages_;
  uint64_t next_message_ = 1;
  // View mode.
  Json log_json_ = nullptr;
};

}  // namespace vsds::monitor
