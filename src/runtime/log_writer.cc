#include "runtime/log_writer.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>

#include "common/error.h"
#include "common/log_metadata.h"

namespace vsds::runtime {

const char* LogHeader() {
  return "t,sequence,state,fault,enc_plunge,enc_pitch,h_m,alpha_rad,h_hat_m,alpha_hat_rad,"
         "h_dot_hat_m_s,alpha_dot_hat_rad_s,law_scale,ref_plunge_n,ref_pitch_nm,force_n,torque_nm,"
         "u_raw_plunge_v,u_raw_pitch_v,u_plunge_v,u_pitch_v,d_hat_plunge_v,d_hat_pitch_v,"
         "y_hat_plunge_n,y_hat_pitch_nm,true_h_m,true_alpha_rad,true_h_dot_m_s,true_alpha_dot_rad_"
         "s,"
         "true_force_n,true_torque_nm,step_ns,wake_latency_ns";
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
  if (file_ != nullptr) std::fclose(file_);  // stays as .partial: not a clean close
}

void LogWriter::Open(const std::string& path,
                     const std::vector<std::pair<std::string, std::string>>& metadata) {
  VSDS_CHECK(file_ == nullptr, "LogWriter::Open called twice");
  path_ = path;
  partial_path_ = path + ".partial";
  // The log may only replace a regular file, and is never written through a link: a stale
  // .partial (or a link planted there) is removed, then created exclusively (O_EXCL|O_NOFOLLOW),
  // so a link that reappears in between makes the open fail instead of redirecting the log.
  struct stat st;
  if (lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode))
    throw InputError(path +
                     ": expected a regular file for the run log (it is a directory, device "
                     "or FIFO)");
  if (unlink(partial_path_.c_str()) != 0 && errno != ENOENT)
    throw InputError(path + ": cannot remove the stale " + partial_path_ + ": " +
                     std::strerror(errno));
  const int fd =
      open(partial_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd >= 0) file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    const int err = errno;
    if (fd >= 0) close(fd);
    throw InputError(path + ": cannot create the log file " + partial_path_ + ": " +
                     std::strerror(err));
  }
  // Metadata lines go through the one escaping format, so a value can never inject lines.
  for (const auto& kv : metadata)
    std::fputs(FormatMetadataLine(kv.first, kv.second).c_str(), file_);
  std::fprintf(file_, "%s\n", LogHeader());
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
  s.push_back('\n');
  if (!io_failed_ && std::fwrite(s.data(), 1, s.size(), file_) != s.size()) io_failed_ = true;
  ++written_;
}

LogWriterSummary LogWriter::Close(const std::vector<std::pair<std::string, std::string>>& trailer) {
  LogWriterSummary summary;
  summary.path = partial_path_;
  if (file_ == nullptr) return summary;
  summary.opened = true;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  for (const auto& kv : trailer) std::fputs(FormatMetadataLine(kv.first, kv.second).c_str(), file_);
  bool ok = !io_failed_ && std::fflush(file_) == 0 && fsync(fileno(file_)) == 0;
  ok = (std::fclose(file_) == 0) && ok;
  file_ = nullptr;
  summary.records_written = written_;
  summary.records_dropped = dropped_.load();
  if (!ok) {
    summary.error = partial_path_ + ": write failed: " + std::strerror(errno);
    return summary;
  }
  if (std::rename(partial_path_.c_str(), path_.c_str()) != 0) {
    summary.error = path_ + ": cannot rename from " + partial_path_ + ": " + std::strerror(errno);
    return summary;
  }
  summary.closed_cleanly = true;
  summary.path = path_;
  return summary;
}

}  // namespace vsds::runtime
