// Status and StatusOr<T>: recoverable errors at library boundaries (bad config,
// malformed snapshot, missing peer).  Exceptions are kept for start-up code
// and caught in main; CHECK-style asserts only guard programmer invariants.
//
//   StatusOr<SimConfig> cfg = LoadSimConfig("urban.yaml");
//   if (!cfg.ok()) { spdlog::error("{}", cfg.status().message()); return 1; }
#ifndef COMMON_STATUS_H_
#define COMMON_STATUS_H_

#include <optional>
#include <string>
#include <utility>

namespace tag {

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return Status(); }
  static Status Error(std::string message) { return Status(std::move(message)); }

  bool ok() const { return !message_.has_value(); }
  const std::string& message() const {
    static const std::string kOk = "OK";
    return message_ ? *message_ : kOk;
  }

 private:
  explicit Status(std::string message) : message_(std::move(message)) {}
  std::optional<std::string> message_;
};

template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {}  // NOLINT
  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace tag

#endif  // COMMON_STATUS_H_
