#include "runtime/log_writer.h"

#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/log_metadata.h"
#include "matfile/mat_writer.h"
#include "runtime/mat_log_sink.h"

namespace vsds::runtime {

const std::vector<LogColumn>& LogColumns() {
  using R = const LogRecord&;
  static const std::vector<LogColumn> columns = {
      {"t", "s", false, [](R r) { return r.t_s; }},
      {"sequence", "", true, [](R r) { return static_cast<double>(r.sequence); }},
      {"state", "", true, [](R r) { return static_cast<double>(r.state); }},
      {"fault", "", true, [](R r) { return static_cast<double>(r.fault); }},
      {"enc_plunge", "counts", true, [](R r) { return static_cast<double>(r.encoder_counts[0]); }},
      {"enc_pitch", "counts", true, [](R r) { return static_cast<double>(r.encoder_counts[1]); }},
      {"h_m", "m", false, [](R r) { return r.q_measured[0]; }},
      {"alpha_rad", "rad", false, [](R r) { return r.q_measured[1]; }},
      {"h_hat_m", "m", false, [](R r) { return r.q_hat[0]; }},
      {"alpha_hat_rad", "rad", false, [](R r) { return r.q_hat[1]; }},
      {"h_dot_hat_m_s", "m/s", false, [](R r) { return r.q_dot_hat[0]; }},
      {"alpha_dot_hat_rad_s", "rad/s", false, [](R r) { return r.q_dot_hat[1]; }},
      {"law_scale", "", false, [](R r) { return r.law_scale; }},
      {"ref_plunge_n", "N", false, [](R r) { return r.reference[0]; }},
      {"ref_pitch_nm", "N*m", false, [](R r) { return r.reference[1]; }},
      {"force_n", "N", false, [](R r) { return r.measured[0]; }},
      {"torque_nm", "N*m", false, [](R r) { return r.measured[1]; }},
      {"u_raw_plunge_v", "V", false, [](R r) { return r.u_raw_v[0]; }},
      {"u_raw_pitch_v", "V", false, [](R r) { return r.u_raw_v[1]; }},
      {"u_plunge_v", "V", false, [](R r) { return r.u_v[0]; }},
      {"u_pitch_v", "V", false, [](R r) { return r.u_v[1]; }},
      {"d_hat_plunge_v", "V", false, [](R r) { return r.disturbance_v[0]; }},
      {"d_hat_pitch_v", "V", false, [](R r) { return r.disturbance_v[1]; }},
      {"y_hat_plunge_n", "N", false, [](R r) { return r.output_estimate[0]; }},
      {"y_hat_pitch_nm", "N*m", false, [](R r) { return r.output_estimate[1]; }},
      {"true_h_m", "m", false, [](R r) { return r.truth_q[0]; }},
      {"true_alpha_rad", "rad", false, [](R r) { return r.truth_q[1]; }},
      {"true_h_dot_m_s", "m/s", false, [](R r) { return r.truth_q_dot[0]; }},
      {"true_alpha_dot_rad_s", "rad/s", false, [](R r) { return r.truth_q_dot[1]; }},
      {"true_force_n", "N", false, [](R r) { return r.truth_measured[0]; }},
      {"true_torque_nm", "N*m", false, [](R r) { return r.truth_measured[1]; }},
      {"step_ns", "ns", false, [](R r) { return r.step_ns; }},
      {"wake_latency_ns", "ns", false, [](R r) { return r.wake_latency_ns; }},
      {"restrain_scale", "", false, [](R r) { return r.restrain_scale; }},
      {"brake", "", true, [](R r) { return static_cast<double>(r.brake); }},
      {"tunnel_stop", "", true, [](R r) { return static_cast<double>(r.tunnel_stop); }},
      {"airspeed_mps", "m/s", false, [](R r) { return r.airspeed_mps; }},
      {"live_change", "", true, [](R r) { return static_cast<double>(r.live_change); }},
      {"overruns", "", true, [](R r) { return static_cast<double>(r.overruns); }},
  };
  return columns;
}

const char* LogHeader() {
  static const std::string header = [] {
    std::string h;
    for (const LogColumn& c : LogColumns()) h += (h.empty() ? "" : ",") + std::string(c.name);
    return h;
  }();
  return header.c_str();
}

bool LogWriterOptions::IsValid(std::string* error) const {
  if (ring_capacity < 16) {
    *error = "log ring_capacity must be at least 16 records";
    return false;
  }
  if (idle_sleep_us < 1 || idle_sleep_us > 100000) {
    *error = "log idle_sleep_us must be in [1, 100000]";
    return false;
  }
  return true;
}

LogWriter::LogWriter(const LogWriterOptions& options)
    : options_(options), ring_(options.ring_capacity) {
  line_.reserve(1024);
}

LogWriter::~LogWriter() {
  if (thread_.joinable()) {
    stop_.store(true);
    thread_.join();
  }
  file_.reset();  // not committed: stays as .partial, not a clean close
}

void LogWriter::Open(const std::string& path,
                     const std::vector<std::pair<std::string, std::string>>& metadata) {
  VSDS_CHECK(!is_open(), "LogWriter::Open called twice");
  path_ = path;
  partial_path_ = path + ".partial";
  if (matfile::IsMatPath(path)) {
    mat_ = std::make_unique<MatLogSink>(path, metadata);
    stop_.store(false);
    thread_ = std::thread([this] { WriterThread(); });
    return;
  }
  // The one safe-write facility: the log only replaces a regular file, its .partial is created
  // exclusively (a planted link is never written through) and kept when the run's log fails.
  AtomicFileWriter::Options fo;
  fo.temporary_suffix = ".partial";
  fo.keep_on_failure = true;
  file_ = std::make_unique<AtomicFileWriter>(path, fo);
  // Metadata lines go through the one escaping format, so a value can never inject lines.
  std::string head;
  for (const auto& kv : metadata) head += FormatMetadataLine(kv.first, kv.second);
  head += LogHeader();
  head += '\n';
  file_->Write(head);
  stop_.store(false);
  thread_ = std::thread([this] { WriterThread(); });
}

bool LogWriter::Push(const LogRecord& record) noexcept {
  if (ring_.TryPush(record)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void LogWriter::WaitForSpace(size_t records) const noexcept {
  while (is_open() && ring_.capacity() - ring_.SizeApprox() < records) {
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

void LogWriter::WriterThread() {
  ConfineHousekeepingThread(options_.housekeeping);
  while (!stop_.load(std::memory_order_acquire)) {
    if (ring_.SizeApprox() == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(options_.idle_sleep_us));
      continue;
    }
    DrainOnce();
  }
  DrainOnce();  // whatever the producer pushed before Close()
}

void LogWriter::DrainOnce() {
  LogRecord r;
  while (ring_.TryPop(&r)) WriteRecord(r);
}

namespace {
// Shortest round-trip decimal of a double ("nan"/"inf" spelled out so a NaN fault stays visible).
void AppendDouble(std::string* s, double v) {
  if (std::isnan(v)) {
    s->append("nan");
    return;
  }
  if (std::isinf(v)) {
    s->append(v > 0 ? "inf" : "-inf");
    return;
  }
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  s->append(buf, res.ptr);
}
template <typename I>
void AppendInt(std::string* s, I v) {
  char buf[24];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  s->append(buf, res.ptr);
}
}  // namespace

void LogWriter::WriteRecord(const LogRecord& r) {
  if (!io_failed_) {
    try {
      if (mat_) {
        mat_->Write(r);
      } else {
        std::string& s = line_;
        s.clear();
        const std::vector<LogColumn>& columns = LogColumns();
        for (size_t c = 0; c < columns.size(); ++c) {
          if (c > 0) s.push_back(',');
          const double v = columns[c].get(r);
          if (columns[c].integral) {
            AppendInt(&s, static_cast<int64_t>(v));
          } else {
            AppendDouble(&s, v);
          }
        }
        s.push_back('\n');
        file_->Write(s);
      }
    } catch (const Error& e) {  // disk full, size limit: reported by Close()
      io_failed_ = true;
      io_error_ = e.what();
    }
  }
  ++written_;
  written_count_.store(written_, std::memory_order_relaxed);
  if (tap_ != nullptr) tap_->OnRecord(r);
}

void LogWriter::Discard() noexcept {
  const bool was_open = is_open();
  if (thread_.joinable()) {
    stop_.store(true, std::memory_order_release);
    thread_.join();
  }
  file_.reset();  // kept as .partial (keep_on_failure), removed here
  mat_.reset();
  // unlink(2): our own .partial, created with O_EXCL; a link planted since goes, not its target.
  if (was_open) ::unlink(partial_path_.c_str());
}

LogWriterSummary LogWriter::Close(const std::vector<std::pair<std::string, std::string>>& trailer) {
  LogWriterSummary summary;
  summary.path = partial_path_;
  if (!is_open()) return summary;
  summary.opened = true;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  summary.records_written = written_;
  summary.records_dropped = dropped_.load();
  try {
    if (io_failed_) throw Error(io_error_);
    if (mat_) {
      mat_->Close(trailer);
    } else {
      std::string tail;
      for (const auto& kv : trailer) tail += FormatMetadataLine(kv.first, kv.second);
      file_->Write(tail);
      file_->Commit();
    }
  } catch (const Error& e) {
    summary.error = e.what();
    file_.reset();  // keeps the .partial
    mat_.reset();
    return summary;
  }
  file_.reset();
  mat_.reset();
  summary.closed_cleanly = true;
  summary.path = path_;
  return summary;
}

}  // namespace vsds::runtime
