// Status and Expected<T>: errors as values at every library boundary.
//
// A Status carries a code and a short message in an inline buffer, so building, copying and
// returning one never touches the heap: a refused frame in the frame loop stays allocation-free.
#pragma once

#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <new>
#include <string_view>
#include <type_traits>
#include <utility>

namespace ep {

enum class StatusCode : uint8_t {
  kOk = 0,
  kInvalidArgument,    // the caller passed something malformed (bad pose, wrong image size)
  kOutOfRange,         // a value outside its documented range
  kCapacityExceeded,   // a fixed capacity was hit; nothing grew
  kNotFound,           // a file, device, shader or key that does not exist
  kCorruptData,        // bytes that fail validation (model file, frame, manifest)
  kUnsupported,        // a feature the device or build does not have
  kFailedPrecondition, // called in the wrong phase (e.g. allocation after start-up)
  kOutOfMemory,        // host or device memory could not be obtained at start-up
  kDeviceLost,         // the Vulkan device was lost
  kTimeout,            // a wait on a fence or a camera ran past its deadline
  kIoError,            // the operating system refused a read or write
  kUnavailable,        // a camera unplugged, a stream ended
  kInternal,           // a bug: an invariant of the runtime itself broke
};

const char* status_code_name(StatusCode code);

class [[nodiscard]] Status {
 public:
  static constexpr size_t kMessageCapacity = 240;

  Status() = default;  // ok
  Status(StatusCode code, std::string_view message);

  static Status ok() { return Status(); }
  // printf-style message; truncated to kMessageCapacity - 1 characters.
  [[gnu::format(printf, 2, 3)]] static Status error(StatusCode code, const char* fmt, ...);

  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const char* message() const { return message_; }

  // Prepends context ("loading model: ...") while keeping the code.
  [[gnu::format(printf, 2, 3)]] Status with_context(const char* fmt, ...) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  char message_[kMessageCapacity] = {};
};

// Either a value or a non-ok Status. Small, no heap, no exceptions.
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : has_value_(true) { new (&storage_) T(std::move(value)); }
  Expected(Status status) : has_value_(false), status_(status) {
    if (status_.is_ok()) status_ = Status(StatusCode::kInternal, "Expected built from an ok Status");
  }
  Expected(const Expected& o) : has_value_(o.has_value_), status_(o.status_) {
    if (has_value_) new (&storage_) T(o.value());
  }
  Expected(Expected&& o) noexcept : has_value_(o.has_value_), status_(o.status_) {
    if (has_value_) new (&storage_) T(std::move(o.value()));
  }
  Expected& operator=(Expected o) noexcept {
    reset();
    has_value_ = o.has_value_;
    status_ = o.status_;
    if (has_value_) new (&storage_) T(std::move(o.value()));
    return *this;
  }
  ~Expected() { reset(); }

  bool has_value() const { return has_value_; }
  explicit operator bool() const { return has_value_; }
  const Status& status() const { return status_; }

  T& value() & { return *std::launder(reinterpret_cast<T*>(&storage_)); }
  const T& value() const& { return *std::launder(reinterpret_cast<const T*>(&storage_)); }
  T&& value() && { return std::move(*std::launder(reinterpret_cast<T*>(&storage_))); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void reset() {
    if (has_value_) value().~T();
    has_value_ = false;
  }
  alignas(T) unsigned char storage_[sizeof(T)];
  bool has_value_;
  Status status_;
};

}  // namespace ep

#define EP_CONCAT_INNER(a, b) a##b
#define EP_CONCAT(a, b) EP_CONCAT_INNER(a, b)

// Returns the Status of `expr` from the enclosing function when it is not ok.
#define EP_RETURN_IF_ERROR(expr)                 \
  do {                                           \
    ::ep::Status ep_status_ = (expr);            \
    if (!ep_status_.is_ok()) return ep_status_;  \
  } while (0)

// `EP_ASSIGN_OR_RETURN(auto x, make_x());` unwraps an Expected or returns its Status.
#define EP_ASSIGN_OR_RETURN(lhs, expr) \
  EP_ASSIGN_OR_RETURN_IMPL(EP_CONCAT(ep_expected_, __LINE__), lhs, expr)
#define EP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                             \
  if (!tmp.has_value()) return tmp.status();     \
  lhs = std::move(tmp).value()
