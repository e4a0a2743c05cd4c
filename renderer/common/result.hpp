#pragma once
// Value-or-error type used across module boundaries instead of exceptions.
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace cumulus {

enum class ErrorKind {
  InvalidArgument,   // the caller's input is wrong (maps to 4xx / exit code 2)
  NotFound,          // a named thing does not exist
  Unsupported,       // the device or build lacks something required
  DeviceLost,        // the Vulkan device failed or a submission timed out
  Io,                // a file could not be read or written
  Corrupt,           // data on disk failed verification
  Cancelled,         // the caller stopped the work (a cancelled job)
  Internal,          // anything else: a bug or an unexpected driver result
};

const char* toString(ErrorKind kind);

struct Error {
  ErrorKind kind = ErrorKind::Internal;
  std::string message;

  // Prefixes the message with context ("loading LUT x: " + message).
  Error withContext(const std::string& context) const { return {kind, context + ": " + message}; }
};

inline Error makeError(ErrorKind kind, std::string message) { return {kind, std::move(message)}; }

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Error error) : v_(std::move(error)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : e_(std::move(error)) {}
  bool ok() const { return !e_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return *e_; }

 private:
  std::optional<Error> e_;
};

using Status = Result<void>;

}  // namespace cumulus

// Propagates an error from an expression returning Result<...>/Status.
#define CUMULUS_TRY(expr)                         \
  do {                                            \
    auto&& cumulus_try_r_ = (expr);               \
    if (!cumulus_try_r_.ok()) return cumulus_try_r_.error(); \
  } while (0)

#define CUMULUS_CONCAT_INNER(a, b) a##b
#define CUMULUS_CONCAT(a, b) CUMULUS_CONCAT_INNER(a, b)
// Declares `lhs` from the value of a Result, or returns its error.
#define CUMULUS_ASSIGN(lhs, expr) CUMULUS_ASSIGN_IMPL(CUMULUS_CONCAT(cumulus_r_, __LINE__), lhs, expr)
#define CUMULUS_ASSIGN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                        \
  if (!tmp.ok()) return tmp.error();        \
  lhs = std::move(tmp).value()
