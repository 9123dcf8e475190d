#pragma once
// Helpers for reading irmocap TOML files with errors that name the file, the key and the fix.
// Internal: toml++ stays out of the installed headers.
#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"

namespace irmocap::internal {

// Our TOML files (rigs, models, sessions, actors) are kilobytes; a bigger one is no such file.
constexpr uint64_t kMaxTomlBytes = 64ull << 20;

// Parses `path`; throws FileError with the file, line and column of a syntax error.
inline toml::table ParseTomlFile(const std::filesystem::path& path) {
  RequireRegularFile(path, kMaxTomlBytes, "TOML file");  // not a FIFO (would block), folder or device
  try {
    return toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    throw FileError(StrCat(path.string(), ":", e.source().begin.line, ":", e.source().begin.column,
                           ": not valid TOML: ", e.description()));
  }
}

// Checks `format = "<expected>/<version>"`; a newer major version is refused.
inline void CheckFormat(const toml::table& table, const std::filesystem::path& path, const std::string& kind,
                        int version) {
  const auto format = table["format"].value<std::string>();
  const std::string expected = kind + "/" + std::to_string(version);
  if (!format) {
    IRMOCAP_THROW(FileError) << path.string() << ": missing key 'format' (expected format = \"" << expected << "\")";
  }
  if (*format != expected) {
    IRMOCAP_THROW(FileError) << path.string() << ": format is \"" << *format << "\" but this reader understands \""
                             << expected << "\"";
  }
}

// Reads tables with a location string used in messages, e.g. "rig.toml: camera 'cam1'".
class TableReader {
 public:
  TableReader(const toml::table& table, std::string where) : table_(table), where_(std::move(where)) {}

  const std::string& where() const { return where_; }

  bool Has(const std::string& key) const { return table_.contains(key); }

  // Numbers in our files are finite: TOML's inf and nan are refused (an infinite translation
  // or focal length is no rig).
  double RequireNumber(const std::string& key) const {
    const auto* node = Node(key);
    if (auto v = node->value<double>()) {
      if (!std::isfinite(*v)) Fail(key, "must be a finite number, not " + std::to_string(*v));
      return *v;
    }
    Fail(key, "must be a number");
  }
  std::optional<double> OptionalNumber(const std::string& key) const {
    if (!Has(key)) return std::nullopt;
    return RequireNumber(key);
  }
  int64_t RequireInteger(const std::string& key) const {
    const auto* node = Node(key);
    if (auto v = node->value_exact<int64_t>()) return *v;
    Fail(key, "must be an integer");
  }
  // An integer in [min, max], checked before it narrows or sizes anything (a width of
  // 4294967936 once wrapped to 640; a history depth of 2^31 to a negative one).
  int64_t RequireIntegerIn(const std::string& key, int64_t min, int64_t max) const {
    const int64_t v = RequireInteger(key);
    if (v < min || v > max) {
      Fail(key, "is " + std::to_string(v) + "; it must be from " + std::to_string(min) + " to " + std::to_string(max));
    }
    return v;
  }
  std::string RequireString(const std::string& key) const {
    const auto* node = Node(key);
    if (auto v = node->value_exact<std::string>()) return *v;
    Fail(key, "must be a string");
  }
  bool RequireBool(const std::string& key) const {
    const auto* node = Node(key);
    if (auto v = node->value_exact<bool>()) return *v;
    Fail(key, "must be true or false");
  }
  std::vector<double> RequireNumbers(const std::string& key, size_t count) const {
    const auto* array = Node(key)->as_array();
    if (array == nullptr || array->size() != count) {
      Fail(key, "must be an array of " + std::to_string(count) + " numbers");
    }
    std::vector<double> out;
    for (const auto& element : *array) {
      auto v = element.value<double>();
      if (!v || !std::isfinite(*v)) Fail(key, "must be an array of " + std::to_string(count) + " finite numbers");
      out.push_back(*v);
    }
    return out;
  }
  std::vector<std::string> RequireStrings(const std::string& key) const {
    const auto* array = Node(key)->as_array();
    if (array == nullptr) Fail(key, "must be an array of strings");
    std::vector<std::string> out;
    for (const auto& element : *array) {
      auto v = element.value_exact<std::string>();
      if (!v) Fail(key, "must be an array of strings");
      out.push_back(*v);
    }
    return out;
  }
  // 3x3 row-major nested arrays.
  std::array<double, 9> RequireMatrix3(const std::string& key) const {
    const auto* rows = Node(key)->as_array();
    std::array<double, 9> out{};
    if (rows == nullptr || rows->size() != 3) Fail(key, "must be a 3x3 array of arrays (row-major)");
    for (size_t r = 0; r < 3; ++r) {
      const auto* row = (*rows)[r].as_array();
      if (row == nullptr || row->size() != 3) Fail(key, "must be a 3x3 array of arrays (row-major)");
      for (size_t c = 0; c < 3; ++c) {
        auto v = (*row)[c].value<double>();
        if (!v || !std::isfinite(*v)) Fail(key, "must be a 3x3 array of finite numbers");
        out[r * 3 + c] = *v;
      }
    }
    return out;
  }

  // Warns (stderr) about keys outside `known`: a typo must not pass unnoticed.
  void WarnUnknownKeys(const std::set<std::string>& known) const {
    for (const auto& [key, value] : table_) {
      if (!known.count(std::string(key.str()))) {
        std::cerr << "irmocap: warning: " << where_ << ": unknown key '" << key.str() << "' ignored\n";
      }
    }
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw FileError(StrCat(where_, ": key '", key, "' ", what));
  }

 private:
  const toml::node* Node(const std::string& key) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) {
      IRMOCAP_THROW(FileError) << where_ << ": missing required key '" << key << "'";
    }
    return node;
  }

  const toml::table& table_;
  std::string where_;
};

}  // namespace irmocap::internal
