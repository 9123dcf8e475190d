#pragma once
// Three tiers of checks (see STYLE.md §5):
//   IRMOCAP_CHECK(cond) << "msg";        internal invariant: only a bug breaks it -> abort with file:line.
//   IRMOCAP_THROW_CHECK(cond) << "msg";  caller error at the API edge -> std::invalid_argument (ValueError).
//   IRMOCAP_THROW(FileError) << "msg";   anything else worth an exception of a chosen type.
#include <sstream>
#include <stdexcept>
#include <string>

namespace irmocap {

// A file that cannot be used as it is: missing, unreadable, malformed, inconsistent.
// The message names the file and says what is wrong and what to do.
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Concatenates anything streamable into a string: throw FileError(StrCat(path, ": bad"));
template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream stream;
  (stream << ... << args);
  return stream.str();
}

namespace internal {

[[noreturn]] void AbortWithMessage(const char* file, int line, const std::string& message);

// Collects a message with operator<< and throws (or aborts) when the full expression ends.
template <typename Exception>
class Thrower {
 public:
  Thrower(const char* file, int line, const char* what) : file_(file), line_(line) {
    if (what != nullptr && what[0] != '\0') stream_ << what << ": ";
  }
  Thrower(const Thrower&) = delete;
  Thrower& operator=(const Thrower&) = delete;
  [[noreturn]] ~Thrower() noexcept(false) { throw Exception(stream_.str()); }
  template <typename T>
  Thrower& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  [[maybe_unused]] const char* file_;
  [[maybe_unused]] int line_;
  std::ostringstream stream_;
};

class Aborter {
 public:
  Aborter(const char* file, int line, const char* what) : file_(file), line_(line) {
    stream_ << "check failed: " << what << " ";
  }
  [[noreturn]] ~Aborter() { AbortWithMessage(file_, line_, stream_.str()); }
  template <typename T>
  Aborter& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  const char* file_;
  int line_;
  std::ostringstream stream_;
};

// Makes `cond ? (void)0 : Voidify() & stream` type-check.
struct Voidify {
  template <typename T>
  void operator&(T&) {}
  template <typename T>
  void operator&(T&&) {}
};

}  // namespace internal
}  // namespace irmocap

#define IRMOCAP_CHECK(cond) \
  (cond) ? (void)0 : ::irmocap::internal::Voidify() & ::irmocap::internal::Aborter(__FILE__, __LINE__, #cond)

#define IRMOCAP_THROW_CHECK(cond)                   \
  (cond) ? (void)0                                  \
         : ::irmocap::internal::Voidify() &         \
               ::irmocap::internal::Thrower<std::invalid_argument>(__FILE__, __LINE__, "")

#define IRMOCAP_THROW(Exception) ::irmocap::internal::Thrower<Exception>(__FILE__, __LINE__, "")
