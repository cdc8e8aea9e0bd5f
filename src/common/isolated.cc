#include "common/isolated.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "common/text.h"

#if defined(__SANITIZE_ADDRESS__)
#define VSDS_ISOLATED_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VSDS_ISOLATED_ASAN 1
#endif
#endif

namespace vsds {

namespace {

// The child's side: bound the address space, run the work, hand its bytes to the parent, and end
// without running the caller's atexit handlers or destructors (they belong to the parent).
[[noreturn]] void ChildMain(int fd, const std::function<std::string()>& work,
                            [[maybe_unused]] const IsolationLimits& limits) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
#ifndef VSDS_ISOLATED_ASAN
  if (limits.memory_bytes > 0) {
    const struct rlimit as = {limits.memory_bytes, limits.memory_bytes};
    ::setrlimit(RLIMIT_AS, &as);
  }
#endif
  std::string out;
  try {
    out = work();
  } catch (...) {
    ::_exit(3);  // `work` reports its own errors in its bytes; anything else is a failure
  }
  const char* p = out.data();
  size_t left = out.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) ::_exit(4);
    p += n;
    left -= static_cast<size_t>(n);
  }
  ::_exit(0);
}

IsolationFailure Failed(IsolationFailure::Kind kind, int code, std::string detail) {
  IsolationFailure f;
  f.kind = kind;
  f.code = code;
  f.detail = std::move(detail);
  return f;
}

}  // namespace

bool IsolationBoundsMemory() {
#ifdef VSDS_ISOLATED_ASAN
  return false;
#else
  return true;
#endif
}

std::string RunIsolated(const std::function<std::string()>& work, const IsolationLimits& limits,
                        IsolationFailure* failure) {
  *failure = IsolationFailure{};
  using Clock = std::chrono::steady_clock;
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(std::max(0.0, limits.time_s)));
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    *failure = Failed(IsolationFailure::Kind::kSystem, errno,
                      std::string("cannot create a pipe: ") + std::strerror(errno));
    return "";
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    *failure = Failed(IsolationFailure::Kind::kSystem, err,
                      std::string("cannot start a process: ") + std::strerror(err));
    return "";
  }
  if (pid == 0) {
    ::close(fds[0]);
    ChildMain(fds[1], work, limits);
  }
  ::close(fds[1]);
  std::string bytes;
  bool timed_out = false;
  char buf[1 << 16];
  while (true) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    struct pollfd pfd = {fds[0], POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;  // re-check the deadline
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child has exited (or closed its end to exit)
    bytes.append(buf, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    *failure = Failed(IsolationFailure::Kind::kTimeout, 0,
                      "did not finish within " + FormatDouble(limits.time_s) + " s");
    return "";
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    *failure = Failed(IsolationFailure::Kind::kSignal, sig,
                      "was killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")");
    return "";
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code != 0) {
    *failure = Failed(IsolationFailure::Kind::kExit, code,
                      "ended with status " + std::to_string(code) + " without its result");
    return "";
  }
  return bytes;
}

}  // namespace vsds
