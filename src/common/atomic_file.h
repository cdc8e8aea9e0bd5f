#pragma once
// Atomic file output: content goes to a temporary file in the destination's directory, is flushed
// and fsync'ed, then renamed over the destination. A reader never sees a half-written file, and a
// failure at any point (exception in the producer, disk full, unwritable directory) leaves the
// destination as it was and removes the temporary file.
#include <functional>
#include <ostream>
#include <string>

namespace vsds {

// Writes `content` to `path` atomically. Throws InputError when the file cannot be created (the
// path is user input) and Error when writing fails midway.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Streams into `path` atomically: `producer` writes to the stream; if it throws, the temporary file
// is removed and the exception propagates; the destination is untouched.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& producer);

// The temporary name used for `path` (same directory, so rename(2) is atomic).
std::string TemporaryPathFor(const std::string& path);

}  // namespace vsds
