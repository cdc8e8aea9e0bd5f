#pragma once
// The threads of this process as the kernel places them (from /proc/self/task): each one's nice
// value and the CPUs it may run on. For tests of where a run's threads go (Linux only).
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

namespace vsds::testing {

struct ThreadPlace {
  pid_t tid = 0;
  int nice = 0;
  std::vector<int> cpus;  // the CPUs its affinity mask allows
  bool Allows(int cpu) const {
    for (int c : cpus) {
      if (c == cpu) return true;
    }
    return false;
  }
};

inline pid_t CurrentTid() { return pid_t(syscall(SYS_gettid)); }

inline std::vector<ThreadPlace> ProcessThreads() {
  std::vector<ThreadPlace> out;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) {
    ThreadPlace t;
    t.tid = pid_t(std::stol(entry.path().filename().string()));
    errno = 0;
    t.nice = getpriority(PRIO_PROCESS, id_t(t.tid));
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(t.tid, sizeof(set), &set) != 0) continue;  // it just ended
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &set)) t.cpus.push_back(c);
    }
    out.push_back(t);
  }
  return out;
}

}  // namespace vsds::testing
