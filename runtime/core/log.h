// Minimal logging to stderr without heap allocation (fixed stack buffer, one write call).
#pragma once

namespace ep {

enum class LogLevel { kDebug = 0, kInfo, kWarning, kError };

// Messages below this level are dropped. Default kWarning; EP_LOG_LEVEL=debug|info|warning|error.
void set_log_level(LogLevel level);
LogLevel log_level();

[[gnu::format(printf, 2, 3)]] void log(LogLevel level, const char* fmt, ...);

}  // namespace ep

#define EP_LOG_DEBUG(...) ::ep::log(::ep::LogLevel::kDebug, __VA_ARGS__)
#define EP_LOG_INFO(...) ::ep::log(::ep::LogLevel::kInfo, __VA_ARGS__)
#define EP_LOG_WARNING(...) ::ep::log(::ep::LogLevel::kWarning, __VA_ARGS__)
#define EP_LOG_ERROR(...) ::ep::log(::ep::LogLevel::kError, __VA_ARGS__)
