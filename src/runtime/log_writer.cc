#include "runtime/log_writer.h"

#include <charconv>
#include <chrono>
#include <cmath>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/log_metadata.h"

namespace vsds::runtime {

const char* LogHeader() {
  return "t,sequence,state,fault,enc_plunge,enc_pitch,h_m,alpha_rad,h_hat_m,alpha_hat_rad,"
         "h_dot_hat_m_s,alpha_dot_hat_rad_s,law_scale,ref_plunge_n,ref_pitch_nm,force_n,torque_nm,"
         "u_raw_plunge_v,u_raw_pitch_v,u_plunge_v,u_pitch_v,d_hat_plunge_v,d_hat_pitch_v,"
         "y_hat_plunge_n,y_hat_pitch_nm,true_h_m,true_alpha_rad,true_h_dot_m_s,true_alpha_dot_rad_"
         "s,"
         "true_force_n,true_torque_nm,step_ns,wake_latency_ns,restrain_scale,brake,tunnel_stop,"
         "airspeed_mps";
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
  VSDS_CHECK(file_ == nullptr, "LogWriter::Open called twice");
  path_ = path;
  partial_path_ = path + ".partial";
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
  while (file_ != nullptr && ring_.capacity() - ring_.SizeApprox() < records) {
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

void LogWriter::WriterThread() {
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
  std::string& s = line_;
  s.clear();
  AppendDouble(&s, r.t_s);
  s.push_back(',');
  AppendInt(&s, r.sequence);
  s.push_back(',');
  AppendInt(&s, r.state);
  s.push_back(',');
  AppendInt(&s, r.fault);
  for (int i = 0; i < 2; ++i) {
    s.push_back(',');
    AppendInt(&s, r.encoder_counts[i]);
  }
  const double* pairs[] = {r.q_measured, r.q_hat, r.q_dot_hat};
  for (const double* p : pairs) {
    for (int i = 0; i < 2; ++i) {
      s.push_back(',');
      AppendDouble(&s, p[i]);
    }
  }
  s.push_back(',');
  AppendDouble(&s, r.law_scale);
  const double* more[] = {r.reference, r.measured,      r.u_raw_v,
                          r.u_v,       r.disturbance_v, r.output_estimate,
                          r.truth_q,   r.truth_q_dot,   r.truth_measured};
  for (const double* p : more) {
    for (int i = 0; i < 2; ++i) {
      s.push_back(',');
      AppendDouble(&s, p[i]);
    }
  }
  s.push_back(',');
  AppendDouble(&s, r.step_ns);
  s.push_back(',');
  AppendDouble(&s, r.wake_latency_ns);
  s.push_back(',');
  AppendDouble(&s, r.restrain_scale);
  s.push_back(',');
  AppendInt(&s, r.brake);
  s.push_back(',');
  AppendInt(&s, r.tunnel_stop);
  s.push_back(',');
  AppendDouble(&s, r.airspeed_mps);
  s.push_back('\n');
  if (!io_failed_) {
    try {
      file_->Write(s);
    } catch (const Error& e) {  // disk full, size limit: reported by Close()
      io_failed_ = true;
      io_error_ = e.what();
    }
  }
  ++written_;
}

LogWriterSummary LogWriter::Close(const std::vector<std::pair<std::string, std::string>>& trailer) {
  LogWriterSummary summary;
  summary.path = partial_path_;
  if (file_ == nullptr) return summary;
  summary.opened = true;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  summary.records_written = written_;
  summary.records_dropped = dropped_.load();
  try {
    if (io_failed_) throw Error(io_error_);
    std::string tail;
    for (const auto& kv : trailer) tail += FormatMetadataLine(kv.first, kv.second);
    file_->Write(tail);
    file_->Commit();
  } catch (const Error& e) {
    summary.error = e.what();
    file_.reset();  // keeps the .partial
    return summary;
  }
  file_.reset();
  summary.closed_cleanly = true;
  summary.path = path_;
  return summary;
}

}  // namespace vsds::runtime
