#include "common/read_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "common/error.h"

namespace vsds {

const char* FileTypeName(unsigned mode) {
  switch (mode & S_IFMT) {
    case S_IFREG:
      return "a regular file";
    case S_IFDIR:
      return "a directory";
    case S_IFIFO:
      return "a FIFO";
    case S_IFCHR:
      return "a character device";
    case S_IFBLK:
      return "a block device";
    case S_IFSOCK:
      return "a socket";
    case S_IFLNK:
      return "a symbolic link";
    default:
      return "not a regular file";
  }
}

std::string ReadRegularFile(const std::string& path, const std::string& what, size_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer before fstat can refuse it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    throw InputError(path + ": cannot open " + what + ": " + std::strerror(errno));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    throw InputError(path + ": cannot read " + what + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path + ": is " + FileTypeName(st.st_mode) + ", expected a " + what);
  }
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    throw InputError(path + ": " + what + " is " + std::to_string(st.st_size) +
                     " bytes, more than the " + std::to_string(max_bytes) + " accepted");
  }
  std::string text;
  text.resize(static_cast<size_t>(st.st_size));
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path + ": cannot read " + what + ": " + std::strerror(errno));
    }
    if (n == 0) break;  // the file shrank while being read: take what is there
    got += static_cast<size_t>(n);
  }
  text.resize(got);
  return text;
}

std::string DataFile(const std::string& relative) {
  const char* dir = std::getenv("VSDS_DATA_DIR");
  const std::string root = dir != nullptr && *dir != '\0' ? dir : VSDS_SOURCE_DATA_DIR;
  return root + "/" + relative;
}

std::string ResolveRelativeTo(const std::string& referring_file, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(referring_file).parent_path() / p).lexically_normal().string();
}

}  // namespace vsds
