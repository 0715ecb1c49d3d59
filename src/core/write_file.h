// Writing a whole file with every failure seen: ofstream and cv::imwrite
// report neither a full disk nor a file-size limit (ulimit -f, SIGXFSZ
// ignored) reliably.
#pragma once

#include <cstddef>
#include <string>

namespace mimic {

// Writes SIZE bytes from DATA to PATH (created or truncated) and closes it.
// Returns "" when every byte was written, else why in a few words (EFBIG
// past a file-size limit, ENOSPC on a full disk), PATH then removed: no
// partial file is left behind.
std::string WriteWholeFile(const std::string& path, const void* data, size_t size);

}  // namespace mimic
