#pragma once
// What every reader's fuzz target checks: whatever the bytes, the reader returns or throws a
// FileError that names the file -- never another exception, a crash, a hang or an allocation
// out of proportion (libFuzzer's -rss_limit_mb and -timeout see to the last two).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "irmocap/util/check.h"

namespace irmocap::fuzz {

inline std::filesystem::path InputFolderOfThisProcess() {
  const char* tmp = std::getenv("TMPDIR");
  return std::filesystem::path(tmp ? tmp : "/tmp") / ("irmocap-fuzz-" + std::to_string(::getpid()));
}

// A folder of this process for the inputs, removed at exit (by its name: the static below is
// destroyed before the handler runs).
inline const std::filesystem::path& InputFolder() {
  static const std::filesystem::path folder = [] {
    std::filesystem::path f = InputFolderOfThisProcess();
    std::filesystem::create_directories(f);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(InputFolderOfThisProcess(), ignored);
    });
    return f;
  }();
  return folder;
}

// The input as a file `name` in the input folder (the readers take paths).
inline std::filesystem::path WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  const std::filesystem::path path = InputFolder() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                               static_cast<std::streamsize>(size));
  return path;
}

[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz: %s\n", what.c_str());
  std::abort();  // libFuzzer keeps the input as a crash
}

// Runs `read(path)` on the input written as `name`; a FileError must name the file.
template <typename Read>
void ExpectFileErrorOrSuccess(const uint8_t* data, size_t size, const std::string& name, Read read) {
  const std::filesystem::path path = WriteInput(data, size, name);
  try {
    read(path);
  } catch (const FileError& e) {
    if (std::string(e.what()).find(path.string()) == std::string::npos) {
      Fail(std::string("a FileError that does not name the file: ") + e.what());
    }
  } catch (const std::exception& e) {
    Fail(std::string("not a FileError: ") + typeid(e).name() + ": " + e.what());
  } catch (...) {
    Fail("an exception that is not a std::exception");
  }
}

}  // namespace irmocap::fuzz
