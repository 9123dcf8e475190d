#pragma once
#include <filesystem>
#include <string_view>

namespace irmocap {

// Writes `contents` to `path` so that readers see either the old file or the complete new one:
// write a temporary file beside it, flush it to disk, then rename it over `path`.
// Throws FileError naming the path when any step fails (the temporary is removed).
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// Reads a whole file; throws FileError naming the path if it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

}  // namespace irmocap
