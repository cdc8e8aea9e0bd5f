#pragma once
// Run log: the real-time loop pushes fixed-size LogRecords into a lock-free SPSC ring; a writer
// thread drains it into CSV (the format `vsds identify` reads: `# key: value` metadata lines, one
// header row, columns selected by name), or into a MAT v7.3 file when the path ends in .mat
// (runtime/mat_log_sink.h). The file is written as OUT.partial and renamed to OUT only
// on a clean Close(), so a crash or kill leaves an obviously incomplete `.partial` and never a
// plausible truncated log. Records that do not fit in the ring are dropped (never waited for) and
// counted.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "runtime/spsc_ring.h"
#include "runtime/timing.h"

namespace vsds {
class AtomicFileWriter;  // common/atomic_file.h
}

namespace vsds::runtime {
class MatLogSink;  // runtime/mat_log_sink.h
}

namespace vsds::runtime {

// One period of the loop. Plain data, copied into the ring.
struct LogRecord {
  double t_s = 0;         // loop time since start
  uint64_t sequence = 0;  // rig sample sequence
  int32_t state = 0;      // SafetyState as int
  int32_t fault = 0;      // FaultReason as int
  int64_t encoder_counts[2] = {0, 0};
  double q_measured[2] = {0, 0};       // h [m], alpha [rad] from the encoders
  double q_hat[2] = {0, 0};            // observer position estimate
  double q_dot_hat[2] = {0, 0};        // observer velocity estimate [m/s, rad/s]
  double law_scale = 0;                // blend weight of the virtual laws, 0..1 (safety.h)
  double restrain_scale = 0;           // blend weight of the restrain laws, 0..1
  int32_t brake = 0;                   // brake output asserted (1) this period
  int32_t tunnel_stop = 0;             // tunnel interlock (wind off request) asserted (1)
  double airspeed_mps = 0;             // the rig's airspeed reading (NaN: no signal)
  double reference[2] = {0, 0};        // F_s(q_hat, q_dot_hat) [N, N m]
  double measured[2] = {0, 0};         // force_n, torque_nm
  double u_raw_v[2] = {0, 0};          // controller output before limits
  double u_v[2] = {0, 0};              // drive voltage written
  double disturbance_v[2] = {0, 0};    // UIE estimate d_e
  double output_estimate[2] = {0, 0};  // controller's y_hat
  double truth_q[2] = {0, 0};          // noiseless state when the rig knows it (else NaN)
  double truth_q_dot[2] = {0, 0};
  double truth_measured[2] = {0, 0};
  double step_ns = 0;          // computation time of this period
  double wake_latency_ns = 0;  // real-time mode: lateness of the wake-up (0 in lock-step)
  int64_t live_change = 0;     // id of the last live change of the laws taken (0: none yet)
  uint64_t overruns = 0;       // real-time mode: overruns of the periods before this one
};

// The non-real-time side of the log (the monitor, src/monitor): the writer thread hands it every
// record it has written. OnRecord must not block for long (it delays the writer, never the loop).
class RecordTap {
 public:
  virtual ~RecordTap() = default;
  virtual void OnRecord(const LogRecord& record) noexcept = 0;
};

// The run log's columns, in order: the one table the CSV and the MAT sink both write from (a
// column added to LogRecord is added there once, in log_writer.cc).
struct LogColumn {
  const char* name;  // CSV header entry and MAT variable name
  const char* unit;  // "" when dimensionless (counts, states, the law scale)
  bool integral;     // an integer field (printed as one in the CSV; exact in a double up to 2^53)
  double (*get)(const LogRecord& r);
};
const std::vector<LogColumn>& LogColumns();

// The CSV column names, in order, joined by commas (no newline).
const char* LogHeader();

struct LogWriterOptions {
  // Ring capacity in records. 65536 records hold 6.5 s of a 10 kHz loop, far more than a disk
  // stall.
  size_t ring_capacity = 65536;
  // How long the writer sleeps when the ring is empty. Short enough that the ring never fills at
  // 10 kHz (1 ms = 10 records), long enough not to burn a core.
  int idle_sleep_us = 1000;
  // The writer thread's place beside a real-time loop (ConfineHousekeepingThread).
  HousekeepingOptions housekeeping;
  bool IsValid(std::string* error) const;
};

struct LogWriterSummary {
  bool opened = false;
  uint64_t records_written = 0;
  uint64_t records_dropped = 0;  // ring full when the loop pushed
  bool closed_cleanly = false;   // renamed from .partial to the final name
  std::string path;              // final path (or the .partial path if not closed cleanly)
  std::string error;             // I/O failure, if any
};

class LogWriter {
 public:
  explicit LogWriter(const LogWriterOptions& options = LogWriterOptions());
  ~LogWriter();  // abandons an unclosed log as OUT.partial
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  // NOT real-time safe. Creates OUT.partial, writes the metadata and the header and starts the
  // writer thread. Throws InputError when the file cannot be created.
  void Open(const std::string& path,
            const std::vector<std::pair<std::string, std::string>>& metadata);

  // Real-time safe: never blocks, allocates or throws. False (and counted) when the ring is full.
  bool Push(const LogRecord& record) noexcept;

  // NOT real-time safe. Drains the ring, appends `trailer` as `# key: value` lines, flushes, fsyncs
  // and renames OUT.partial to OUT. Returns the summary (also after an I/O error, which it
  // reports).
  LogWriterSummary Close(const std::vector<std::pair<std::string, std::string>>& trailer);
  // NOT real-time safe. For a run that never started: stops the writer and removes OUT.partial
  // without renaming it, so a previous OUT stays as it was. Nothing when not open.
  void Discard() noexcept;

  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  // Producer side, NOT for real-time use: sleeps until at least `records` slots are free (lock-step
  // runs have no deadline, so they wait for the disk instead of dropping records).
  void WaitForSpace(size_t records) const noexcept;
  bool is_open() const noexcept { return file_ != nullptr || mat_ != nullptr; }
  // Before Open(): every record written is also handed to `tap` (on the writer thread).
  void SetTap(RecordTap* tap) noexcept { tap_ = tap; }
  // Records written so far (the writer thread's count; exact after Close()).
  uint64_t written() const noexcept { return written_count_.load(std::memory_order_relaxed); }

 private:
  void WriterThread();
  void DrainOnce();
  void WriteRecord(const LogRecord& r);

  LogWriterOptions options_;
  SpscRing<LogRecord> ring_;
  std::unique_ptr<AtomicFileWriter> file_;  // CSV sink; null: not open as CSV
  std::unique_ptr<MatLogSink> mat_;         // MAT sink; null: not open as MAT
  std::string path_, partial_path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> dropped_{0};
  uint64_t written_ = 0;
  std::atomic<uint64_t> written_count_{0};
  RecordTap* tap_ = nullptr;
  bool io_failed_ = false;
  std::string io_error_;  // the first write failure, writer thread only until Close()
  std::string line_;      // formatting buffer, writer thread only
};

}  // namespace vsds::runtime
