#include "embodied/core/status.h"

#include <cstdio>
#include <cstring>

namespace ep {

const char* status_code_name(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kOutOfRange: return "out of range";
    case StatusCode::kCapacityExceeded: return "capacity exceeded";
    case StatusCode::kNotFound: return "not found";
    case StatusCode::kCorruptData: return "corrupt data";
    case StatusCode::kUnsupported: return "unsupported";
    case StatusCode::kFailedPrecondition: return "failed precondition";
    case StatusCode::kOutOfMemory: return "out of memory";
    case StatusCode::kDeviceLost: return "device lost";
    case StatusCode::kTimeout: return "timeout";
    case StatusCode::kIoError: return "i/o error";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kInternal: return "internal error";
  }
  return "unknown";
}

Status::Status(StatusCode code, std::string_view message) : code_(code) {
  const size_t n = message.size() < kMessageCapacity - 1 ? message.size() : kMessageCapacity - 1;
  std::memcpy(message_, message.data(), n);
  message_[n] = '\0';
}

Status Status::error(StatusCode code, const char* fmt, ...) {
  Status s;
  s.code_ = code;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(s.message_, kMessageCapacity, fmt, args);
  va_end(args);
  return s;
}

Status Status::with_context(const char* fmt, ...) const {
  if (is_ok()) return *this;
  Status s;
  s.code_ = code_;
  va_list args;
  va_start(args, fmt);
  int n = std::vsnprintf(s.message_, kMessageCapacity, fmt, args);
  va_end(args);
  if (n < 0) n = 0;
  if (static_cast<size_t>(n) < kMessageCapacity - 3) {
    std::snprintf(s.message_ + n, kMessageCapacity - n, ": %s", message_);
  }
  return s;
}

}  // namespace ep
