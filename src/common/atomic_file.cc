#include "common/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <vector>

#include "common/error.h"
#include "common/read_file.h"

namespace vsds {

namespace {

constexpr size_t kBufferBytes = size_t{64} << 10;

// The process's file-creation mask, read without changing it (umask(2) can only be read by
// setting it, which races with other threads creating files). Linux >= 4.7 shows it in
// /proc/self/status; elsewhere the common default 022 is assumed.
mode_t ProcessUmask() {
  FILE* f = std::fopen("/proc/self/status", "re");
  if (f == nullptr) return 022;
  char line[256];
  unsigned mask = 022;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::sscanf(line, "Umask: %o", &mask) == 1) break;
  }
  std::fclose(f);
  return static_cast<mode_t>(mask & 0777);
}

// Refuses a destination that exists and is not a regular file (lstat: a symbolic link at the
// destination is fine, rename replaces the link). Returns the mode bits of an existing regular
// destination (the new file keeps them), or 0644 less the umask for a new one (what open(2) with
// 0644 gave before the temporary files were made with mkostemp, which creates them 0600).
mode_t CheckDestination(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return 0644 & ~ProcessUmask();
    throw InputError(path + ": cannot write output file: " + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode)) return 0644 & ~ProcessUmask();
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path + ": is " + std::string(FileTypeName(st.st_mode)) +
                     ", expected a regular file (or a new name) to write; refusing to replace it");
  }
  return st.st_mode & 07777;
}

}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::string& path) : AtomicFileWriter(path, Options()) {}

AtomicFileWriter::AtomicFileWriter(const std::string& path, const Options& options)
    : path_(path), options_(options) {
  if (path.empty()) throw InputError("output file: empty path");
  const mode_t mode = CheckDestination(path);
  if (options_.temporary_suffix.empty()) {
    std::vector<char> name(path.begin(), path.end());
    const char kPattern[] = ".tmp.XXXXXX";
    name.insert(name.end(), kPattern, kPattern + sizeof(kPattern));  // with the NUL
    fd_ = ::mkostemp(name.data(), O_CLOEXEC);
    if (fd_ >= 0) tmp_ = name.data();
  } else {
    tmp_ = path + options_.temporary_suffix;
    if (::unlink(tmp_.c_str()) != 0 && errno != ENOENT) {
      throw InputError(path + ": cannot remove the stale " + tmp_ + ": " + std::strerror(errno));
    }
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  }
  if (fd_ < 0) {
    throw InputError(path + ": cannot create output file: " + std::strerror(errno));
  }
  // mkostemp creates 0600; a vsds output is as readable as any file the user makes.
  if (::fchmod(fd_, mode) != 0) {
    const std::string why = std::strerror(errno);
    Discard();
    throw InputError(path + ": cannot set the permissions of " + tmp_ + ": " + why);
  }
  buffer_.reserve(kBufferBytes);
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  if (options_.keep_on_failure && fd_ >= 0) {
    // What was buffered belongs to the evidence too: best effort, errors ignored (we are
    // already on a failure path and must not throw from a destructor).
    size_t done = 0;
    while (done < buffer_.size()) {
      const ssize_t n = ::write(fd_, buffer_.data() + done, buffer_.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      done += static_cast<size_t>(n);
    }
  }
  Discard();
}

void AtomicFileWriter::Discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!tmp_.empty() && !options_.keep_on_failure) ::unlink(tmp_.c_str());
}

void AtomicFileWriter::Flush() {
  if (fd_ < 0) throw Error(tmp_ + ": write after a failure");
  const char* p = buffer_.data();
  size_t left = buffer_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = std::strerror(errno);
      Discard();
      throw Error(tmp_ + ": write failed: " + why);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  buffer_.clear();
}

void AtomicFileWriter::Write(std::string_view data) {
  if (committed_) throw Error(path_ + ": write after commit");
  if (buffer_.size() + data.size() > kBufferBytes) Flush();
  if (data.size() >= kBufferBytes) {
    buffer_.assign(data);
    Flush();
  } else {
    buffer_.append(data);
  }
}

void AtomicFileWriter::Commit() {
  if (committed_) return;
  Flush();
  if (::fsync(fd_) != 0) {
    const std::string why = std::strerror(errno);
    Discard();
    throw Error(tmp_ + ": fsync failed: " + why);
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const std::string why = std::strerror(errno);
    Discard();
    throw Error(tmp_ + ": close failed: " + why);
  }
  try {
    CheckDestination(path_);  // it may have been replaced by a device or a directory meanwhile
  } catch (...) {
    Discard();
    throw;
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    Discard();
    throw InputError(path_ + ": cannot replace output file: " + why);
  }
  committed_ = true;
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  AtomicFileWriter w(path);
  w.Write(content);
  w.Commit();
}

void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& producer) {
  // The producer writes into memory first: outputs are small (configs, models, reports), and this
  // way an exception from the producer never touches the file system at all.
  std::ostringstream buffer;
  producer(buffer);
  if (!buffer) throw Error(path + ": formatting output failed");
  WriteFileAtomically(path, buffer.str());
}

}  // namespace vsds
