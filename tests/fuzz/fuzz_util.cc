#include "fuzz_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstring>

namespace vsds::fuzz {

namespace {
const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string pattern =
        std::string(base != nullptr && *base != '\0' ? base : "/tmp") + "/vsds-fuzz-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) {
      std::perror("vsds fuzz: mkdtemp");
      std::abort();
    }
    return pattern;
  }();
  return dir;
}
}  // namespace

std::string WriteInput(const uint8_t* data, size_t size, const std::string& extension) {
  const std::string path = ScratchDir() + "/input" + extension;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) {
    std::perror("vsds fuzz: open");
    std::abort();
  }
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n <= 0) {
      std::perror("vsds fuzz: write");
      std::abort();
    }
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  return path;
}

}  // namespace vsds::fuzz
