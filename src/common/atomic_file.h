#pragma once
// Atomic file output, the one way vsds writes a file: content goes to a new temporary file in the
// destination's directory, is flushed and fsync'ed, then renamed over the destination. A reader
// never sees a half-written file, and a failure at any point (exception in the producer, disk
// full, unwritable directory) leaves the destination as it was and removes the temporary file.
//
// The writes cannot be redirected: the temporary file is created with O_CREAT|O_EXCL (mkostemp,
// a fresh random name, or a fixed name for AtomicFileWriter::Options::temporary_suffix), which
// never follows a symbolic link and never opens an existing file, so a link planted at the
// temporary name in a shared folder is not written through. A destination that exists and is not
// a regular file (a directory, a character device such as /dev/null, a FIFO, a socket) is refused
// before anything is written and again just before the rename; a symbolic link at the destination
// is replaced by the new file, its target is never touched.
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

namespace vsds {

// Writes `content` to `path` atomically. Throws InputError when the file cannot be created (the
// path is user input) and Error when writing fails midway.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Streams into `path` atomically: `producer` writes to the stream; if it throws, the temporary file
// is removed and the exception propagates; the destination is untouched.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& producer);

// An atomic write that is streamed over time (a run log): Write() as often as needed, Commit()
// once. Destroyed without Commit(), the temporary file is removed (or kept, see Options), the
// destination is untouched. Not for the real-time thread: Write() buffers and calls write(2).
class AtomicFileWriter {
 public:
  struct Options {
    // Empty: a fresh name "<path>.tmp.XXXXXX". Otherwise the temporary file is "<path><suffix>"
    // (e.g. ".partial", for a log a user should find after a crash): a stale one left by an
    // earlier crash is removed first (unlink removes a planted symbolic link, not its target),
    // then the name is created with O_EXCL, so a link planted in between makes it fail, never
    // write through.
    std::string temporary_suffix;
    // Leave the temporary file in place, with what was written so far, when destroyed without
    // Commit() (the .partial of a run whose log failed is evidence worth keeping).
    bool keep_on_failure = false;
  };

  // Checks the destination and creates the temporary file. Throws InputError naming `path`.
  explicit AtomicFileWriter(const std::string& path);
  AtomicFileWriter(const std::string& path, const Options& options);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  // Appends `data` (buffered, 64 KiB). Throws Error naming the temporary file on a write failure
  // (disk full); after that the writer is failed and Commit() throws.
  void Write(std::string_view data);
  // Flushes, fsyncs, re-checks the destination and renames the temporary file over it. Throws
  // (InputError when the destination became a non-regular file, Error on I/O failure); on any
  // failure the destination is as it was.
  void Commit();

  const std::string& path() const { return path_; }
  const std::string& temporary_path() const { return tmp_; }
  bool committed() const { return committed_; }

 private:
  void Flush();
  void Discard() noexcept;

  std::string path_;
  std::string tmp_;
  Options options_;
  int fd_ = -1;
  std::string buffer_;
  bool committed_ = false;
};

}  // namespace vsds
