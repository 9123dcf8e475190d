// A session folder's session.toml and frames.csv, from one input: the part before the first
// line "%%" is session.toml, the rest frames.csv (so the fuzzer varies both and their agreement).
#include <string_view>

#include "fuzz_file.h"
#include "irmocap/source/session_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find("\n%%\n");
  const std::string_view toml = input.substr(0, split);
  const std::string_view csv = split == std::string_view::npos ? std::string_view() : input.substr(split + 4);
  const auto toml_path = irmocap::fuzz::WriteInput(reinterpret_cast<const uint8_t*>(toml.data()), toml.size(),
                                                   "session.toml");
  irmocap::fuzz::WriteInput(reinterpret_cast<const uint8_t*>(csv.data()), csv.size(), "frames.csv");
  const std::filesystem::path folder = toml_path.parent_path();
  try {
    irmocap::SessionInfo::Load(folder);
  } catch (const irmocap::FileError& e) {
    if (std::string(e.what()).find(folder.string()) == std::string::npos) {
      irmocap::fuzz::Fail(std::string("a FileError that does not name the file: ") + e.what());
    }
  } catch (const std::exception& e) {
    irmocap::fuzz::Fail(std::string("not a FileError: ") + e.what());
  }
  return 0;
}
