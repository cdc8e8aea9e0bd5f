#pragma once
// Reading a whole input file (a log, a JSON file) into memory, for every reader of vsds. A path
// that is a directory, a FIFO or a device is refused up front with a message saying so (reading a
// directory "succeeds" with zero bytes through iostreams, and a FIFO can block forever).
#include <string>

namespace vsds {

// The contents of the regular file `path`. `what` names the kind of file for messages ("log
// file", "JSON file"). Throws InputError naming the path: missing, unreadable, not a regular
// file, or larger than `max_bytes` (the guard against a 100 GB "log" exhausting memory).
std::string ReadRegularFile(const std::string& path, const std::string& what,
                            size_t max_bytes = size_t{4} << 30);

// A committed data file by its path under data/ ("rig/default.json"): $VSDS_DATA_DIR/<relative>
// when that variable is set (an installed or relocated tree), else the source tree's data/.
std::string DataFile(const std::string& relative);

// `path` as named inside the file `referring_file` (a design naming its models): absolute paths
// as they are, relative ones relative to that file's folder, lexically normalized.
std::string ResolveRelativeTo(const std::string& referring_file, const std::string& path);

// "a directory", "a FIFO", "a character device", ... for a st_mode (messages).
const char* FileTypeName(unsigned mode);

}  // namespace vsds
