// Without libFuzzer (GCC builds, ctest): runs the fuzz target once on every file named on the
// command line or found in the folders named, so a corpus stays a regression test.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  size_t inputs = 0;
  auto run = [&](const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    ++inputs;
  };
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path arg(argv[i]);
    if (std::filesystem::is_directory(arg)) {
      for (const auto& entry : std::filesystem::directory_iterator(arg))
        if (entry.is_regular_file()) run(entry.path());
    } else {
      run(arg);
    }
  }
  std::printf("%zu inputs, no failure\n", inputs);
  // The peak resident memory of this program (VmHWM: of its own address space, not the parent's
  // it was forked from), for bench/reader_memory.py.
  if (std::getenv("IRMOCAP_FUZZ_REPORT_RSS")) {
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("VmHWM:", 0) == 0) std::printf("%s\n", line.c_str());
  }
  return inputs > 0 ? 0 : 1;  // an empty corpus is a mistake, not a pass
}
